//! A frame as a render graph: options in, declared passes out. Stages that are switched off are
//! simply not declared, and passes whose results nobody reads are culled by the graph (e.g. the
//! tone-mapping pass when the HDR image is read back).
//!
//! ```text
//!                              shadow_maps_0   shadow_maps_k
//!                                    │               │
//! gbuffer ─> environment ─> light_batch_0 ─> ... ─> light_batch_k ─> [resolve] ─> [glow] ─> tonemap ─> readback
//! ```

use anyhow::{Context as _, Result};
use ash::vk;
use probelight_graph::{
    ClearValue, CompileOptions, CompiledGraph, ImageDesc, ImageHandle, Import, LoadOp, PassKind,
    Plan, RenderGraph, ResourceId,
};

use crate::passes::accumulate::RunningMean;
use crate::passes::gbuffer::GBufferLayout;
use crate::passes::glow::GlowSettings;
use crate::passes::light_batch::Samples;
use crate::passes::shadow::{ShadowCache, ShadowKey};
use crate::passes::{present, readback, resolve};
use crate::renderer::{Renderer, SceneGpu};
use crate::vk::{execute, executor, Buffer, ExecuteOptions, FrameTimings, Imports, RecordCtx};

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
    /// `None`: no glow passes in the graph.
    pub glow: Option<GlowSettings>,
    /// Multiply `exposure` by `-ln(0.82) / L_avg` (`L_avg`: the log-average luminance of the
    /// image entering tone mapping), which maps `L_avg` to 18% grey.
    pub auto_exposure: bool,
    pub output: Output,
    pub alias_transients: bool,
    pub poison_transients: bool,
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
}

/// Declares every pass up to tone mapping; returns the graph, the HDR image as it enters tone
/// mapping and the tone-mapped image. What reads them ([`declare`]: a readback;
/// [`declare_presented`]: a window) decides which passes survive culling.
pub fn declare_shaded(
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
    caches: &mut FrameCaches,
) -> Shaded {
    let mut graph = RenderGraph::new();
    let bindings = scene.bindings(renderer);
    let passes = &renderer.passes;
    let mut mean_import = None;
    let mut shadow_import = None;
    let finished_mean = caches
        .mean
        .as_deref_mut()
        .and_then(|mean| mean.import_finished(&mut graph));
    let hdr = match finished_mean {
        // A still view whose mean is complete: only the post-processing runs (an exposure or
        // glow change re-runs tone mapping and glow alone).
        Some((mean, id)) => {
            mean_import = Some(id);
            mean
        }
        None => {
            let (hdr, shadows) = declare_scene(&mut graph, renderer, scene, settings, caches);
            shadow_import = shadows;
            // A still view: from here on the frame shows the running mean of its frames.
            match caches.mean.as_deref_mut() {
                Some(mean) => {
                    let (accumulated, id) =
                        passes.accumulate.add(&mut graph, &bindings, &hdr, mean);
                    mean_import = Some(id);
                    accumulated
                }
                None => hdr,
            }
        }
    };
    let hdr = match &settings.glow {
        Some(glow) => passes
            .glow
            .add(&mut graph, &bindings, &passes.resolve, &hdr, glow),
        None => hdr,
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
    Shaded {
        graph,
        hdr,
        ldr,
        shadow_import,
        mean_import,
    }
}

/// What a frame keeps across frames, each optional: the shadow maps (re-rendered only when
/// their inputs change) and the running mean of a still view.
#[derive(Default)]
pub struct FrameCaches<'a> {
    pub shadows: Option<&'a mut ShadowCache>,
    pub mean: Option<&'a mut RunningMean>,
}

impl FrameCaches<'_> {
    /// `imports` with the images of the caches the frame imported.
    pub fn imports(
        &self,
        mut imports: Imports,
        shadow: Option<ResourceId>,
        mean: Option<ResourceId>,
    ) -> Imports {
        if let (Some(id), Some(cache)) = (shadow, self.shadows.as_deref()) {
            let (image, view) = cache.image();
            imports.images.push((id, image, view));
        }
        if let (Some(id), Some(mean)) = (mean, self.mean.as_deref()) {
            let (image, view) = mean.image();
            imports.images.push((id, image, view));
        }
        imports
    }

    /// The frame declared last ran (`ok`) or failed: what the caches now hold.
    pub fn frame_finished(&mut self, ok: bool) {
        if let Some(cache) = self.shadows.as_deref_mut() {
            if ok {
                cache.maps.filled();
            } else {
                cache.maps.invalidate();
            }
        }
        if let Some(mean) = self.mean.as_deref_mut() {
            if ok {
                mean.frame_done();
            } else {
                mean.frame_failed();
            }
        }
    }
}

/// The scene's image at output size, before the post-processing: shadow maps (kept in
/// `caches.shadows` when given), G-buffer, environment, light batches, resolve. Returns it and
/// the shadow cache's import id.
fn declare_scene(
    graph: &mut RenderGraph<RecordCtx>,
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
    caches: &mut FrameCaches,
) -> (ImageHandle, Option<ResourceId>) {
    let bindings = scene.bindings(renderer);
    let passes = &renderer.passes;
    let scale = settings.ssaa as f32;
    // Shadow maps only when something casts a shadow.
    let shadows =
        settings.shadows && scene.draws.iter().any(|d| d.casts_shadow) && scene.light_count > 0;
    let gbuffer = passes
        .gbuffer
        .add(graph, &bindings, &scene.draws, scale, settings.gbuffer);
    let mut hdr = passes
        .environment
        .add(graph, &bindings, &gbuffer, renderer.hdr_format, scale);
    // With a cache, all maps live in its image, re-rendered only when what they are made from
    // changed; without, each batch renders its own into a transient array.
    let mut shadow_import = None;
    let cached_maps = match caches.shadows.as_deref_mut() {
        Some(cache) if shadows => {
            let key = ShadowKey {
                generation: scene.shadow_generation,
                resolution: settings.shadow_resolution,
                maps: scene.shadow_map_count,
            };
            let import = cache.maps.import(graph, &key);
            shadow_import = Some(import.handle().id());
            Some(match import {
                Import::Kept(maps) => maps,
                Import::Stale(maps) => passes.shadow.add_into(
                    graph,
                    &bindings,
                    &scene.draws,
                    "shadow_maps",
                    0..scene.shadow_map_count,
                    maps,
                ),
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
    for (index, first) in (0..scene.light_count).step_by(batch as usize).enumerate() {
        let lights = first..(first + batch).min(scene.light_count);
        // The maps this batch's lights share (a map whose lights straddle two batches is
        // rendered for each).
        let maps = scene.maps_of(lights.clone());
        let (shadow_maps, first_map) = match &cached_maps {
            Some(all) => (Some(all.clone()), 0),
            None => (
                shadows.then(|| {
                    passes.shadow.add(
                        graph,
                        &bindings,
                        &scene.draws,
                        settings.shadow_resolution,
                        maps.clone(),
                        index as u32,
                    )
                }),
                maps.start,
            ),
        };
        let light_batch = |graph: &mut RenderGraph<RecordCtx>, target, load, samples| {
            passes.light_batch.add(
                graph,
                &bindings,
                &gbuffer,
                shadow_maps.as_ref(),
                renderer.fallback_shadow_map.view,
                target,
                load,
                lights.clone(),
                first_map,
                samples,
                settings.ssaa,
                index as u32,
            )
        };
        match flat.take() {
            Some(target) => {
                hdr = light_batch(graph, hdr, LoadOp::Load, Samples::EdgeSamples);
                // The first batch clears the flat target, the others add to it.
                let load = if index == 0 {
                    LoadOp::Clear(ClearValue::Color([0.0; 4]))
                } else {
                    LoadOp::Load
                };
                flat = Some(light_batch(graph, target, load, Samples::FlatPixels));
            }
            None => hdr = light_batch(graph, hdr, LoadOp::Load, Samples::EverySample),
        }
    }
    let hdr = match (settings.ssaa > 1, flat) {
        (true, Some(flat)) => passes.resolve.add_onto(graph, &bindings, &hdr, flat),
        (true, None) => passes.resolve.add(graph, &bindings, &hdr),
        (false, _) => hdr,
    };
    (hdr, shadow_import)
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
}

/// Declares the whole headless frame: [`declare_shaded`], then the readback of `settings.output`.
pub fn declare(
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
    caches: &mut FrameCaches,
) -> FrameGraph {
    let Shaded {
        mut graph,
        hdr,
        ldr,
        shadow_import,
        mean_import,
    } = declare_shaded(renderer, scene, settings, caches);
    let bindings = scene.bindings(renderer);
    // Resolve, glow and tone mapping sanitise what they read (NaN -> 0, +Inf -> HDR_MAX). When
    // none of them reads the scene's image, a 1:1 box filter guards the EXR: blending many
    // light batches into fp16 can overflow to +Inf on drivers that do not saturate. It also
    // turns a running mean (fp32) into the HDR format the readback decodes.
    let unguarded = settings.ssaa == 1 || mean_import.is_some();
    let hdr = if settings.output == Output::Hdr && unguarded && settings.glow.is_none() {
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
    FrameGraph {
        graph,
        readback,
        readback_bytes,
        shadow_import,
        mean_import,
    }
}

/// Declares the frame for a window: [`declare_shaded`], then a blit of the tone-mapped image
/// into an imported swapchain image of `swapchain_format`, which the graph leaves in
/// `PRESENT_SRC_KHR`. Returns the frame and the id to import the swapchain image under.
pub fn declare_presented(
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
    swapchain_format: vk::Format,
    caches: &mut FrameCaches,
) -> (Shaded, ResourceId) {
    let mut shaded = declare_shaded(renderer, scene, settings, caches);
    let (swapchain_id, swapchain) = present::add(&mut shaded.graph, &shaded.ldr, swapchain_format);
    shaded
        .graph
        .add_pass("present", PassKind::Graphics)
        .present(swapchain);
    (shaded, swapchain_id)
}

fn texel_bytes(format: vk::Format) -> u64 {
    match format {
        vk::Format::R32G32B32A32_SFLOAT => 16,
        _ => 8,
    }
}

/// Compiles a declared graph against the device's real image sizes (asked of the device, no
/// image created), for the output size of `settings`.
pub fn compile(
    renderer: &Renderer,
    graph: RenderGraph<RecordCtx>,
    settings: &FrameSettings,
) -> Result<CompiledGraph<RecordCtx>> {
    let ctx = &renderer.ctx;
    resolve::check_supersampled_size(
        &ctx.properties.limits,
        settings.width,
        settings.height,
        settings.ssaa,
    )?;
    let sizes = |image: &probelight_graph::PlannedImage| {
        let r = executor::image_memory_requirements(ctx, image);
        (r.size, r.alignment)
    };
    let options = CompileOptions {
        output_width: settings.width,
        output_height: settings.height,
        image_memory: Some(&sizes),
        alias_transients: settings.alias_transients,
    };
    graph.compile(&options).context("compiling the frame graph")
}

/// A rendered frame, read back.
pub struct RenderedFrame {
    pub width: u32,
    pub height: u32,
    /// `Output::Hdr`: RGB f32 per pixel; `Output::Ldr`: empty.
    pub hdr_rgb: Vec<[f32; 3]>,
    /// `Output::Ldr`: RGBA8 sRGB per pixel; `Output::Hdr`: empty.
    pub ldr_rgba: Vec<u8>,
    pub timings: FrameTimings,
    pub plan: Plan,
}

/// Declares, compiles and executes one frame and reads its output back.
pub fn render(
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
) -> Result<RenderedFrame> {
    render_cached(renderer, scene, settings, &mut FrameCaches::default())
}

/// [`render`] with what `caches` keeps across frames: kept shadow maps (a frame whose lights,
/// geometry and shadow settings are those of the maps renders no shadow map) and a running mean
/// (the frame reads back the mean of every frame rendered into it).
pub fn render_cached(
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
    caches: &mut FrameCaches,
) -> Result<RenderedFrame> {
    let ctx = &renderer.ctx;
    let FrameGraph {
        graph,
        readback: readback_id,
        readback_bytes,
        shadow_import,
        mean_import,
    } = declare(renderer, scene, settings, caches);
    let mut compiled = compile(renderer, graph, settings)?;
    let mut buffer = Buffer::new(
        ctx,
        "readback",
        readback_bytes,
        vk::BufferUsageFlags::TRANSFER_DST,
        gpu_allocator::MemoryLocation::GpuToCpu,
    )?;
    let imports = caches.imports(
        Imports {
            images: Vec::new(),
            buffers: vec![(readback_id, buffer.buffer)],
        },
        shadow_import,
        mean_import,
    );
    let options = ExecuteOptions {
        poison_transients: settings.poison_transients,
    };
    let timings = execute(ctx, &mut compiled, &imports, &options);
    caches.frame_finished(timings.is_ok());
    let result = timings.map(|timings| {
        let bytes = &buffer.mapped()[..readback_bytes as usize];
        let (hdr_rgb, ldr_rgba) = match settings.output {
            Output::Hdr => (decode_hdr(bytes, renderer.hdr_format), Vec::new()),
            Output::Ldr => (Vec::new(), bytes.to_vec()),
        };
        RenderedFrame {
            width: settings.width,
            height: settings.height,
            hdr_rgb,
            ldr_rgba,
            timings,
            plan: compiled.plan.clone(),
        }
    });
    buffer.destroy(ctx);
    result
}

fn decode_hdr(bytes: &[u8], format: vk::Format) -> Vec<[f32; 3]> {
    if format == vk::Format::R32G32B32A32_SFLOAT {
        bytes
            .chunks_exact(16)
            .map(|t| {
                let c = |i: usize| f32::from_le_bytes([t[i], t[i + 1], t[i + 2], t[i + 3]]);
                [c(0), c(4), c(8)]
            })
            .collect()
    } else {
        bytes
            .chunks_exact(8)
            .map(|t| {
                let c = |i: usize| half::f16::from_le_bytes([t[i], t[i + 1]]).to_f32();
                [c(0), c(2), c(4)]
            })
            .collect()
    }
}

/// Per-pass timings as Chrome trace / Perfetto JSON ("X" events, microseconds): GPU passes on
/// one track, laid end to end in execution order, and the CPU recording on another.
pub fn chrome_trace(timings: &FrameTimings) -> serde_json::Value {
    let mut events = Vec::new();
    let mut start_us = 0.0;
    for (name, ms) in &timings.passes {
        events.push(serde_json::json!({
            "name": name, "cat": "gpu", "ph": "X", "pid": 1, "tid": 1,
            "ts": start_us, "dur": ms * 1e3,
        }));
        start_us += ms * 1e3;
    }
    events.push(serde_json::json!({
        "name": "record", "cat": "cpu", "ph": "X", "pid": 1, "tid": 2,
        "ts": 0.0, "dur": timings.cpu_record_ms * 1e3,
    }));
    serde_json::json!({ "traceEvents": events, "displayTimeUnit": "ms" })
}
