//! A frame as a render graph: options in, declared passes out. Stages that are switched off are
//! simply not declared, and passes whose results nobody reads are culled by the graph (e.g. the
//! tone-mapping pass when the HDR image is read back).
//!
//! ```text
//!                   shadow_maps_0, light_tiles_0   shadow_maps_k, light_tiles_k
//!                                    │               │
//! gbuffer ─> environment ─> light_batch_0 ─> ... ─> light_batch_k ─> [resolve] ─> [coverage_resolve] ─> [glow] ─> tonemap ─> readback
//!                                                                                       │
//!                                                                                   [coverage]
//! ```
//!
//! Each `light_tiles_i` reads the G-buffer and tells its light batch which shadow maps each
//! tile needs looked up (`passes::light_tiles`); `coverage` draws the G-buffer's meshes on a
//! finer grid, so that `coverage_resolve` weighs each pixel on the outline against the
//! background by the share the geometry covers (`passes::coverage`).

use anyhow::Result;
use ash::vk;
use probelight_graph::{
    ClearValue, ImageDesc, ImageHandle, Import, LoadOp, PassKind, RenderGraph, ResourceId,
};

use crate::passes::accumulate::PostProcessing;
use crate::passes::debug_view::DebugView;
use crate::passes::debug_view::ShadowLookups;
use crate::passes::gbuffer::{GBuffer, GBufferLayout};
use crate::passes::glow::GlowSettings;
use crate::passes::light_batch::{Samples, ShadowArrays};
use crate::passes::shadow::ShadowKey;
pub use crate::passes::shadow_moments::ShadowFilter;
use crate::passes::{present, readback, FrameBindings};
use crate::renderer::{Renderer, SceneGpu};
use crate::vk::RecordCtx;

mod caches;
mod render;

pub use caches::{ensure_running_mean, ensure_shadow_cache, FrameCaches};
pub use render::{compile, decode_hdr, render, render_cached, RenderedFrame};

/// Which image the frame reads back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// The linear HDR image as it enters tone mapping (RGB float).
    Hdr,
    /// The tone-mapped 8-bit sRGB image (RGBA8).
    Ldr,
}

/// Which samples of a supersampled G-buffer the light batches shade.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SsaaShading {
    /// Every sample of a pixel at silhouettes, creases and material edges; one sample (the
    /// pixel's mean surface) where all of its samples lie on one smooth surface.
    Edges,
    /// Every sample (plain supersampling).
    EverySample,
}

impl std::str::FromStr for SsaaShading {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "edges" => Ok(SsaaShading::Edges),
            "all" => Ok(SsaaShading::EverySample),
            other => Err(format!("expected edges or all, got '{other}'")),
        }
    }
}

/// Per-frame settings (resolved from the command line and the scene file).
#[derive(Clone, Debug)]
pub struct FrameSettings {
    pub width: u32,
    pub height: u32,
    pub batch: u32,
    pub gbuffer: GBufferLayout,
    pub shadows: bool,
    pub shadow_resolution: u32,
    /// At most this many shadow maps; lights beyond it share them (`crate::shadows`).
    pub shadow_maps: u32,
    pub exposure: f32,
    /// Supersampling factor per axis: the scene is shaded at `ssaa` times the output size and
    /// box-filtered down (1 = off, no resolve pass).
    pub ssaa: u32,
    /// Which supersamples the light batches shade.
    pub ssaa_shading: SsaaShading,
    /// How the light batches filter the shadow maps.
    pub shadow_filter: ShadowFilter,
    /// Look a map up only in the tiles of the G-buffer where it can find a shadow
    /// (`passes::light_tiles`); false: every map everywhere.
    pub shadow_culling: bool,
    /// The G-buffer draws each mesh as its coarsest copy that stays within a share of a
    /// sample (`crate::scene::lod`); false: every mesh in full.
    pub geometry_lod: bool,
    /// The G-buffer and the shadow maps cull the back faces of solids seen from outside
    /// (`crate::scene::solid`: the same image up to the shadow maps' depth bias); false:
    /// every triangle both sides.
    pub back_face_culling: bool,
    /// Pixels on the scene's outline against the background are weighed by the share of them
    /// the geometry covers, counted on a finer grid (`passes::coverage`); false: by the
    /// share of their samples.
    pub coverage: bool,
    /// `None`: no glow passes in the graph.
    pub glow: Option<GlowSettings>,
    /// Strength S of the vignette, `C (1 - S r^2)` (`passes::vignette`); `None`: no vignette
    /// pass in the graph.
    pub vignette: Option<f32>,
    /// Multiply `exposure` by `-ln(0.82) / L_avg` (`L_avg`: the log-average luminance of the
    /// image entering tone mapping), which maps `L_avg` to 18% grey.
    pub auto_exposure: bool,
    pub output: Output,
    pub alias_transients: bool,
    /// `ExecuteOptions::poison_transients` (tests).
    pub poison_transients: Option<crate::vk::Poison>,
    /// Count each pass's primitives and shader invocations (`render --stats`).
    pub pipeline_statistics: bool,
    /// Show a G-buffer target or a shadow map instead of the shaded image (no light batches,
    /// glow or tone mapping; a still view's mean is left alone).
    pub debug_view: Option<DebugView>,
}

/// The frame's graph and the id of the buffer its last pass fills.
pub struct FrameGraph {
    pub graph: RenderGraph<RecordCtx>,
    pub readback: ResourceId,
    pub readback_bytes: u64,
    /// With a shadow cache: the id to import its image under.
    pub shadow_import: Option<ResourceId>,
    /// With a running mean: the id to import its image under.
    pub mean_import: Option<ResourceId>,
    /// With a running mean: the id to import its post-processed image under.
    pub shown_import: Option<ResourceId>,
    /// The triangles the G-buffer draws (0 when the frame draws none).
    pub gbuffer_triangles: u64,
}

/// Declares every pass up to tone mapping; returns the graph, the HDR image as it enters tone
/// mapping and the tone-mapped image. What reads them ([`declare`]: a readback;
/// [`present()`]: a window) decides which passes survive culling.
pub fn declare_shaded(
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
    caches: &mut FrameCaches,
) -> Result<Shaded> {
    let mut graph = RenderGraph::new();
    let bindings = scene.bindings(renderer);
    let passes = &renderer.passes;
    let mut mean_import = None;
    let mut shadow_import = None;
    let mut gbuffer_triangles = 0;
    if let Some(view) = settings.debug_view {
        let images = declare_scene(&mut graph, renderer, scene, settings, caches)?;
        let glow_levels = match view {
            DebugView::GlowLevel(_) => {
                let glow = settings.glow.unwrap_or_default();
                let hdr = &images.hdr;
                (passes.glow).levels(&mut graph, &bindings, &passes.resolve, hdr, &glow)
            }
            _ => Vec::new(),
        };
        let glow_level = match view {
            DebugView::GlowLevel(level) => {
                glow_levels.get(level as usize - 1).or(glow_levels.last())
            }
            _ => None,
        };
        let images_in = (&images.gbuffer, images.shadow_maps.as_ref(), glow_level);
        let lookups = (&images.lookups, settings.ssaa);
        let ldr = (passes.debug_view).add(&mut graph, &bindings, images_in, lookups, view);
        return Ok(Shaded {
            graph,
            hdr: images.hdr,
            ldr,
            shadow_import: images.shadow_import,
            mean_import: None,
            shown_import: None,
            gbuffer_triangles: images.gbuffer_triangles,
        });
    }
    let post = PostProcessing {
        glow: settings.glow,
        vignette: settings.vignette,
    };
    // A still view whose mean is complete and kept post-processed: an exposure change
    // re-runs tone mapping alone.
    let kept_shown = match caches.mean.as_deref_mut() {
        Some(mean) if mean.is_finished() && post.any() => mean.import_shown(&mut graph, &post),
        _ => None,
    };
    let (hdr, shown_import) = match kept_shown {
        Some(shown) => {
            let id = shown.id();
            (shown, Some(id))
        }
        None => {
            let finished_mean = caches
                .mean
                .as_deref_mut()
                .and_then(|mean| mean.import_finished(&mut graph));
            let (hdr, accumulates) = match finished_mean {
                // A still view whose mean is complete: only the post-processing runs (a glow
                // change re-runs it from the mean).
                Some((mean, id)) => {
                    mean_import = Some(id);
                    (mean, false)
                }
                None => {
                    let SceneImages {
                        hdr,
                        shadow_import: shadows,
                        gbuffer_triangles: triangles,
                        ..
                    } = declare_scene(&mut graph, renderer, scene, settings, caches)?;
                    shadow_import = shadows;
                    gbuffer_triangles = triangles;
                    // A still view: from here on the frame shows the running mean of its frames.
                    match caches.mean.as_deref_mut() {
                        Some(mean) => {
                            let (accumulated, id) =
                                passes.accumulate.add(&mut graph, &bindings, &hdr, mean);
                            mean_import = Some(id);
                            (accumulated, true)
                        }
                        None => (hdr, false),
                    }
                }
            };
            // Where the mean is complete once this frame has run, its last post-processing
            // pass renders into the kept image.
            let shown = match caches.mean.as_deref_mut() {
                Some(mean) if post.any() => mean.shown_target(&mut graph, &post, accumulates),
                _ => None,
            };
            let shown_import = shown.as_ref().map(ImageHandle::id);
            let hdr =
                declare_post_processing(&mut graph, renderer, &bindings, settings, hdr, shown);
            (hdr, shown_import)
        }
    };
    let mean_log_luminance = settings.auto_exposure.then(|| {
        passes
            .resolve
            .add_mean_log_luminance(&mut graph, &bindings, &hdr)
    });
    let ldr = passes.tonemap.add(
        &mut graph,
        &bindings,
        &hdr,
        settings.exposure,
        mean_log_luminance.as_ref(),
    );
    Ok(Shaded {
        graph,
        hdr,
        ldr,
        shadow_import,
        mean_import,
        shown_import,
        gbuffer_triangles,
    })
}

/// The glow and the vignette of `hdr`, as `settings` ask; the last of them renders into `into`
/// where given (a still view's kept post-processed mean), else into a new image.
fn declare_post_processing(
    graph: &mut RenderGraph<RecordCtx>,
    renderer: &Renderer,
    bindings: &FrameBindings,
    settings: &FrameSettings,
    hdr: ImageHandle,
    into: Option<ImageHandle>,
) -> ImageHandle {
    let passes = &renderer.passes;
    let (glow_into, vignette_into) = match settings.vignette {
        Some(_) => (None, into),
        None => (into, None),
    };
    let hdr = match &settings.glow {
        Some(glow) => (passes.glow).add(graph, bindings, &passes.resolve, &hdr, glow, glow_into),
        None => hdr,
    };
    match settings.vignette {
        Some(strength) => (passes.vignette).add(graph, bindings, &hdr, strength, vignette_into),
        None => hdr,
    }
}

/// What [`declare_scene`] declared.
struct SceneImages {
    /// The shaded image at output size.
    hdr: ImageHandle,
    gbuffer: GBuffer,
    /// With a shadow cache: all shadow maps, and the id to import them under.
    shadow_maps: Option<ImageHandle>,
    shadow_import: Option<ResourceId>,
    /// What the first light batch looks up (the `shadow-lookups` debug view).
    lookups: ShadowLookups,
    /// The triangles the G-buffer draws.
    gbuffer_triangles: u64,
}

/// The scene's image at output size, before the post-processing: shadow maps (kept in
/// `caches.shadows` when given), G-buffer, environment, light batches, resolve, the outline's
/// coverage.
fn declare_scene(
    graph: &mut RenderGraph<RecordCtx>,
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
    caches: &mut FrameCaches,
) -> Result<SceneImages> {
    let bindings = scene.bindings(renderer);
    let passes = &renderer.passes;
    let setup = renderer.pass_setup();
    let scale = settings.ssaa as f32;
    // Shadow maps only when something casts a shadow.
    let shadows =
        settings.shadows && scene.draws.iter().any(|d| d.casts_shadow) && scene.light_count > 0;
    // With geometry level of detail, each mesh's copy for the supersampled image at the
    // current camera.
    let gbuffer_draws = scene.gbuffer_draws(
        settings.height * settings.ssaa,
        settings.geometry_lod,
        settings.back_face_culling,
    );
    let shadow_draws = scene.shadow_draws(settings.back_face_culling);
    let gbuffer_triangles = gbuffer_draws
        .iter()
        .map(|draw| u64::from(draw.index_count / 3))
        .sum();
    let gbuffer = passes
        .gbuffer
        .add(graph, &bindings, &gbuffer_draws, scale, settings.gbuffer);
    let mut hdr = passes
        .environment
        .add(graph, &bindings, &gbuffer, renderer.hdr_format, scale);
    // With a cache, all maps live in its image, re-rendered only when what they are made from
    // changed; without, each batch renders its own into a transient array.
    let mut shadow_import = None;
    let moments = settings.shadow_filter == ShadowFilter::Moments;
    let all_maps = 0..scene.shadow_map_count;
    // Depth maps `range` of batch `index` in a transient array, and with pre-filtered maps
    // their moments (into `kept`, a cache's image, when given).
    let render_maps = |graph: &mut RenderGraph<RecordCtx>,
                       range: std::ops::Range<u32>,
                       index: u32,
                       kept: Option<ImageHandle>| {
        let resolution = settings.shadow_resolution;
        let (draws, maps) = (&shadow_draws, range.clone());
        let shares = scene.shadow_map_shares(maps.clone());
        let depths = (passes.shadow).add(graph, &bindings, draws, resolution, maps, &shares, index);
        let moments = moments.then(|| {
            let filter = &passes.shadow_moments;
            match kept {
                Some(kept) => filter.add_into(graph, &bindings, &depths, range, kept, index),
                None => filter.add(graph, &bindings, &depths, range, index),
            }
        });
        ShadowArrays {
            depths: Some(depths),
            moments,
        }
    };
    let cached_maps = match caches.shadows.as_deref_mut() {
        Some(cache) if shadows => {
            let key = ShadowKey {
                generation: scene.shadow_generation,
                resolution: settings.shadow_resolution,
                maps: scene.shadow_map_count,
            };
            let import = cache.maps.import(graph, &key);
            shadow_import = Some(import.handle().id());
            // The cache holds what the light batches read: the depths, or their moments.
            Some(match (import, moments) {
                (Import::Kept(maps), false) => ShadowArrays::depths(maps),
                (Import::Kept(moments), true) => ShadowArrays {
                    depths: None,
                    moments: Some(moments),
                },
                (Import::Stale(maps), false) => ShadowArrays::depths(passes.shadow.add_into(
                    graph,
                    &bindings,
                    &shadow_draws,
                    "shadow_maps",
                    (all_maps.clone(), &scene.shadow_map_shares(all_maps.clone())),
                    maps,
                )),
                (Import::Stale(kept), true) => render_maps(graph, all_maps.clone(), 0, Some(kept)),
            })
        }
        _ => None,
    };
    let batch = settings.batch.max(1);
    // Edge-aware supersampling: a second, output-sized target for the pixels shaded once.
    let edge_aware =
        settings.ssaa > 1 && settings.ssaa_shading == SsaaShading::Edges && scene.light_count > 0;
    let mut flat = edge_aware.then(|| {
        graph.create_image(
            "hdr_flat",
            ImageDesc::output_relative(renderer.hdr_format, 1.0),
        )
    });
    // Per batch of lights: their shadow maps, then their shading. A batch's shadow maps are
    // dead once it is shaded, so every batch's maps can share one allocation.
    let gbuffer_size = (
        settings.width * settings.ssaa.max(1),
        settings.height * settings.ssaa.max(1),
    );
    let mut lookups = ShadowLookups::default();
    let culled = shadows && settings.shadow_culling;
    for (index, lights) in scene.batches(batch, culled).into_iter().enumerate() {
        // The maps this batch's lights share (a map whose lights straddle two batches is
        // rendered for each).
        let maps = scene.maps_of(lights.clone());
        let (shadow_maps, first_map) = match &cached_maps {
            Some(all) => (Some(all.clone()), 0),
            None => (
                shadows.then(|| render_maps(graph, maps.clone(), index as u32, None)),
                maps.start,
            ),
        };
        // Which of those maps each tile of the G-buffer needs looked up.
        let tiles = shadow_maps.as_ref().filter(|_| culled).map(|arrays| {
            let (lights, maps, moments) = (lights.clone(), maps.clone(), arrays.moments.is_some());
            let (size, ssaa) = (gbuffer_size, settings.ssaa);
            let tiles = &passes.light_tiles;
            tiles.add(
                graph,
                &bindings,
                &gbuffer,
                size,
                ssaa,
                lights,
                maps,
                moments,
                index as u32,
            )
        });
        if index == 0 && shadow_maps.is_some() {
            lookups = ShadowLookups {
                maps: maps.len() as u32,
                tiles: tiles.clone(),
            };
        }
        let light_batch = |graph: &mut RenderGraph<RecordCtx>, target, load, samples| {
            passes.light_batch.add(
                &setup,
                graph,
                &bindings,
                &gbuffer,
                shadow_maps.as_ref(),
                tiles.as_ref(),
                target,
                load,
                lights.clone(),
                scene.upward_irradiance(lights.clone()),
                first_map,
                samples,
                settings.ssaa,
                index as u32,
            )
        };
        match flat.take() {
            Some(target) => {
                hdr = light_batch(graph, hdr, LoadOp::Load, Samples::EdgeSamples)?;
                // The first batch clears the flat target, the others add to it.
                let load = if index == 0 {
                    LoadOp::Clear(ClearValue::Color([0.0; 4]))
                } else {
                    LoadOp::Load
                };
                flat = Some(light_batch(graph, target, load, Samples::FlatPixels)?);
            }
            None => hdr = light_batch(graph, hdr, LoadOp::Load, Samples::EverySample)?,
        }
    }
    let resolved = match (settings.ssaa > 1, flat) {
        (true, Some(flat)) => passes.resolve.add_onto(graph, &bindings, &hdr, flat),
        (true, None) => passes.resolve.add(graph, &bindings, &hdr),
        (false, _) => hdr.clone(),
    };
    let max_dimension = crate::passes::largest_attachment_side(&renderer.ctx.properties.limits);
    // Coverage only where something is drawn (without geometry every pixel is background),
    // and in the first frames of an accumulated mean.
    let covered = scene.accumulated_frame() < crate::passes::coverage::COVERED_FRAMES;
    let rate = if settings.coverage && covered && !gbuffer_draws.is_empty() {
        let (w, h) = (settings.width, settings.height);
        crate::passes::coverage::coverage_rate(w, h, settings.ssaa, max_dimension)
    } else {
        None
    };
    let hdr = match rate {
        Some(rate) => passes.coverage.add(
            &setup,
            graph,
            &bindings,
            &gbuffer_draws,
            rate,
            &resolved,
            &hdr,
            &gbuffer,
            settings.ssaa.max(1),
        )?,
        None => resolved,
    };
    Ok(SceneImages {
        hdr,
        gbuffer,
        shadow_maps: cached_maps.and_then(|c| c.depths.or(c.moments)),
        shadow_import,
        lookups,
        gbuffer_triangles,
    })
}

/// What [`declare_shaded`] declared.
pub struct Shaded {
    pub graph: RenderGraph<RecordCtx>,
    /// The HDR image as it enters tone mapping.
    pub hdr: ImageHandle,
    /// The tone-mapped image.
    pub ldr: ImageHandle,
    /// With a shadow cache: the id to import its image under.
    pub shadow_import: Option<ResourceId>,
    /// With a running mean: the id to import its image under.
    pub mean_import: Option<ResourceId>,
    /// With a running mean: the id to import its post-processed image under.
    pub shown_import: Option<ResourceId>,
    /// The triangles the G-buffer draws (0 when the frame draws none).
    pub gbuffer_triangles: u64,
}

/// Declares the whole headless frame: [`declare_shaded`], then the readback of `settings.output`.
pub fn declare(
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
    caches: &mut FrameCaches,
) -> Result<FrameGraph> {
    let Shaded {
        mut graph,
        hdr,
        ldr,
        shadow_import,
        mean_import,
        shown_import,
        gbuffer_triangles,
    } = declare_shaded(renderer, scene, settings, caches)?;
    let bindings = scene.bindings(renderer);
    // Resolve, glow, vignette and tone mapping sanitise what they read (NaN -> 0, +Inf ->
    // HDR_MAX). When none of them reads the scene's image, a 1:1 box filter guards the EXR:
    // blending many light batches into fp16 can overflow to +Inf on drivers that do not
    // saturate. It also turns a running mean (fp32) into the HDR format the readback decodes.
    let unguarded = settings.ssaa == 1 || mean_import.is_some();
    let post = settings.glow.is_some() || settings.vignette.is_some();
    let hdr = if settings.output == Output::Hdr && unguarded && !post {
        renderer
            .passes
            .resolve
            .add_box_filter(&mut graph, &bindings, "sanitize", &hdr, 1.0)
    } else {
        hdr
    };
    let pixels = settings.width as u64 * settings.height as u64;
    let (image, readback_bytes) = match settings.output {
        Output::Hdr => (&hdr, pixels * texel_bytes(renderer.hdr_format)),
        Output::Ldr => (&ldr, pixels * 4),
    };
    let readback = readback::add(&mut graph, image, readback_bytes);
    Ok(FrameGraph {
        graph,
        readback,
        readback_bytes,
        shadow_import,
        mean_import,
        shown_import,
        gbuffer_triangles,
    })
}

/// Ends a window's frame (after [`declare_shaded`] and what the window draws onto its
/// tone-mapped image): a blit of `ldr` into an imported swapchain image of
/// `swapchain_format`, which the graph leaves in `PRESENT_SRC_KHR`. Returns the id to import
/// the swapchain image under.
pub fn present(
    graph: &mut RenderGraph<RecordCtx>,
    ldr: &ImageHandle,
    swapchain_format: vk::Format,
) -> ResourceId {
    let (swapchain_id, swapchain) = present::add(graph, ldr, swapchain_format);
    graph
        .add_pass("present", PassKind::Graphics)
        .present(swapchain);
    swapchain_id
}

/// Bytes per texel of the HDR formats the renderer uses (RGBA32F or RGBA16F).
pub fn texel_bytes(format: vk::Format) -> u64 {
    match format {
        vk::Format::R32G32B32A32_SFLOAT => 16,
        _ => 8,
    }
}
