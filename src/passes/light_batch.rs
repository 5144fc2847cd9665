//! Light-batch passes: ceil(N / K) fullscreen passes, each shading K lights from the G-buffer
//! and its batch's shadow-map array and adding them into the HDR target. A far-plane triangle
//! with a GREATER depth test against the read-only G-buffer depth skips background pixels.
//!
//! Edge-aware supersampling (`--ssaa S`, `--ssaa-shading edges`) splits each batch in two:
//! [`Samples::EdgeSamples`] at S times the output size shades only the samples of pixels that
//! span a silhouette, crease or material edge, and [`Samples::FlatPixels`] at the output size
//! shades every other pixel once, at the mean of its samples' surface, into a second target
//! that the resolve adds to the box-filtered first (`ResolvePass::add_onto`).

use std::ops::Range;

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::gbuffer::{GBuffer, GBufferLayout};
use super::light_tiles::TileMasks;
use super::PassSetup;
use super::{formats, FrameBindings};
use crate::vk::pipeline::{Blend, Pipeline, PipelineDesc};
use crate::vk::RecordCtx;

/// Which fragments of a light-batch pass shade (`SAMPLES` in `light_batch.frag`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Samples {
    /// Every G-buffer sample.
    EverySample = 0,
    /// At the supersampled size: the samples of pixels that span an edge.
    EdgeSamples = 1,
    /// At the output size: each pixel whose samples lie on one smooth surface, once.
    FlatPixels = 2,
}

impl Samples {
    const ALL: [Samples; 3] = [
        Samples::EverySample,
        Samples::EdgeSamples,
        Samples::FlatPixels,
    ];

    fn name(self) -> &'static str {
        match self {
            Samples::EverySample | Samples::EdgeSamples => "light_batch",
            Samples::FlatPixels => "light_batch_flat",
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct BatchConstants {
    /// rgb: the irradiance the batch's lights give an upward-facing surface, unshadowed
    /// (`SceneGpu::upward_irradiance`).
    upward_irradiance: [f32; 4],
    first: u32,
    count: u32,
    first_map: u32,
    /// The supersampling factor S: S x S G-buffer samples per output pixel.
    shading_block: u32,
    /// The map of the tile masks' bit 0, G-buffer samples per tile side, and the masks'
    /// words that hold the batch's maps.
    mask_first_map: u32,
    tile_side: u32,
    mask_words: u32,
}

/// How a light batch looks its shadow maps up (`SHADOWS`, `MOMENTS` and `CULLED` in
/// `light_batch.frag`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Lookup {
    shadows: bool,
    /// Pre-filtered moments instead of PCF.
    moments: bool,
    /// Only the maps the pixel's tile needs (`super::light_tiles`), not every map everywhere.
    culled: bool,
}

impl Lookup {
    const NO_SHADOWS: Lookup = Lookup::new(false, false, false);
    const ALL: [Lookup; 5] = [
        Lookup::NO_SHADOWS,
        Lookup::new(true, false, false),
        Lookup::new(true, false, true),
        Lookup::new(true, true, false),
        Lookup::new(true, true, true),
    ];

    const fn new(shadows: bool, moments: bool, culled: bool) -> Self {
        Lookup {
            shadows,
            moments,
            culled,
        }
    }
}

/// What a light-batch pipeline is specialised for (the specialization constants of
/// `light_batch.frag`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Variant {
    samples: Samples,
    lookup: Lookup,
    layout: GBufferLayout,
    /// With shadows: whether a surface reflects the environment (`REFLECTION_SHADOWS`).
    reflection_shadows: bool,
}

impl Variant {
    /// Every variant a frame can use: each (samples) x (lookup) x (G-buffer layout), and with
    /// shadows once with the reflection's shadowing and once without (54 pipelines).
    fn all() -> impl Iterator<Item = Variant> {
        Samples::ALL.into_iter().flat_map(|samples| {
            Lookup::ALL.into_iter().flat_map(move |lookup| {
                [GBufferLayout::Lean, GBufferLayout::Paper]
                    .into_iter()
                    .flat_map(move |layout| {
                        let reflection: &[bool] = if lookup.shadows {
                            &[false, true]
                        } else {
                            &[false]
                        };
                        reflection.iter().map(move |&reflection_shadows| Variant {
                            samples,
                            lookup,
                            layout,
                            reflection_shadows,
                        })
                    })
            })
        })
    }

    /// The variant's pipeline, built the first time a frame asks for it.
    fn pipeline(self, setup: &PassSetup) -> Result<Pipeline> {
        let name = format!("{} ({self:?})", self.samples.name());
        let specialization = [
            (0, self.lookup.shadows as u32),
            (1, (self.layout == GBufferLayout::Paper) as u32),
            (2, self.samples as u32),
            (3, self.lookup.moments as u32),
            (4, self.lookup.culled as u32),
            (5, self.reflection_shadows as u32),
        ];
        // The flat pass runs at the output size, smaller than the G-buffer's depth: it finds
        // the background in the G-buffer instead of by a depth test.
        let depth_test = self.samples != Samples::FlatPixels;
        setup.pipeline(&PipelineDesc {
            push_constant_bytes: std::mem::size_of::<BatchConstants>() as u32,
            depth_format: depth_test.then_some(formats::DEPTH),
            depth_compare: depth_test.then_some(vk::CompareOp::GREATER),
            blend: Blend::Additive,
            specialization: &specialization,
            ..PipelineDesc::fullscreen(&name, "light_batch.frag", &[setup.hdr_format])
        })
    }
}

/// The light batch's pipelines: one per `Variant` of its shader, built on first use (a frame
/// uses one to three of the 54, and lavapipe takes tens of milliseconds to build each).
pub struct LightBatchPass;

impl LightBatchPass {
    /// Builds the default frame's variant, so that a shader that does not compile fails here
    /// (at start-up, or in a shader reload, which then keeps the pipelines in use).
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let default = Variant {
            samples: Samples::EverySample,
            lookup: Lookup::new(true, false, true),
            layout: GBufferLayout::Lean,
            reflection_shadows: false,
        };
        default.pipeline(setup)?;
        Ok(LightBatchPass)
    }

    /// Builds every variant (what a test checks); returns how many there are.
    pub fn build_every_variant(&self, setup: &PassSetup) -> Result<usize> {
        Variant::all()
            .map(|v| v.pipeline(setup))
            .collect::<Result<Vec<_>>>()
            .map(|built| built.len())
    }

    /// Declares the light-batch pass of `lights` that shades `samples`, adding into `hdr`
    /// (the supersampled target, or for [`Samples::FlatPixels`] the output-sized one), which
    /// starts from `load`.
    /// `shadow_maps` are the batch's shadow-map arrays (layer 0 is the frame's map
    /// `first_map`), or, with shadows off, the bindings' fallback shadow map; the batch shades
    /// the lights and looks the maps up where its `tiles` say, or without masks (the fallback
    /// tile masks bound for both) everywhere. `ssaa` is the G-buffer's samples per output
    /// pixel and axis; `upward_irradiance` is what the lights give an upward-facing surface
    /// unshadowed. The variant of the shader these call for is built with `setup` the first
    /// time a frame asks for it.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &self,
        setup: &PassSetup,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        gbuffer: &GBuffer,
        shadow_maps: Option<&ShadowArrays>,
        tiles: Option<&TileMasks>,
        hdr: ImageHandle,
        load: LoadOp,
        lights: Range<u32>,
        upward_irradiance: [f32; 4],
        first_map: u32,
        samples: Samples,
        ssaa: u32,
        batch_index: u32,
    ) -> Result<ImageHandle> {
        let lookup = match shadow_maps {
            None => Lookup::NO_SHADOWS,
            Some(maps) => Lookup::new(true, maps.moments.is_some(), tiles.is_some()),
        };
        let variant = Variant {
            samples,
            lookup,
            layout: gbuffer.layout,
            reflection_shadows: lookup.shadows && bindings.reflection_shadows,
        };
        let pipeline = variant.pipeline(setup)?;
        let mut pass = BoundPass::graphics(graph, &format!("{}_{batch_index}", samples.name()));
        if samples != Samples::FlatPixels {
            pass.graph_pass().read_depth(&gbuffer.depth);
        }
        let (nearest, shadow) = (bindings.samplers.nearest, bindings.samplers.shadow);
        let depths = shadow_maps.and_then(|m| m.depths.as_ref());
        let maps = (depths, bindings.fallback_shadow_map);
        pass.uniform(bindings.frame)
            .sample(&gbuffer.depth, nearest)
            .sample(&gbuffer.albedo_metallic, nearest)
            .sample(&gbuffer.normal_roughness, nearest);
        bind_shadow_maps(&mut pass, maps, shadow)
            .texel_buffer(bindings.lights)
            .texture(bindings.environment, bindings.samplers.linear)
            // The paper's positions or the lean layout's facet normals.
            .sample(&gbuffer.fourth, nearest)
            .texel_buffer(bindings.shadow_maps);
        bind_shadow_maps(&mut pass, maps, nearest);
        // Binding 10, read only with --shadow-filter moments; otherwise the depths stand in.
        match shadow_maps.and_then(|m| m.moments.as_ref()) {
            Some(moments) => pass.sample_array(moments, bindings.samplers.moments),
            None => bind_shadow_maps(&mut pass, maps, nearest),
        };
        // Binding 11: the environment's reflection, which the batch shadows.
        pass.sample(&gbuffer.reflection, nearest);
        // Bindings 12 and 13: the maps each tile needs looked up, and those it needs shaded.
        match tiles {
            Some(tiles) => pass
                .sample(&tiles.lookups, nearest)
                .sample(&tiles.facing, nearest),
            None => pass
                .texture(bindings.fallback_tile_masks, nearest)
                .texture(bindings.fallback_tile_masks, nearest),
        };
        let hdr = pass.color(hdr, load);
        pass.draw_fullscreen(
            pipeline,
            BatchConstants {
                upward_irradiance,
                first: lights.start,
                count: lights.len() as u32,
                first_map,
                shading_block: ssaa.max(1),
                mask_first_map: tiles.map_or(0, |t| t.first_map),
                tile_side: tiles.map_or(0, |t| t.tile_side),
                mask_words: tiles.map_or(0, |t| t.words),
            },
        );
        Ok(hdr)
    }
}

/// A light batch's shadow maps, with layer 0 for the batch's first map: their depths, and
/// with `--shadow-filter moments` their filtered moments (`super::shadow_moments`), which is
/// all the batch then reads (a frame with kept moments has no depths).
#[derive(Clone, Debug)]
pub struct ShadowArrays {
    pub depths: Option<ImageHandle>,
    pub moments: Option<ImageHandle>,
}

impl ShadowArrays {
    pub fn depths(depths: ImageHandle) -> Self {
        ShadowArrays {
            depths: Some(depths),
            moments: None,
        }
    }
}

/// Binds the batch's shadow maps with `sampler`, or with shadows off the constant fallback
/// image, which is never sampled but keeps the descriptor valid.
fn bind_shadow_maps<'p, 'g>(
    pass: &'p mut BoundPass<'g>,
    (maps, fallback): (Option<&ImageHandle>, vk::ImageView),
    sampler: vk::Sampler,
) -> &'p mut BoundPass<'g> {
    match maps {
        Some(maps) => pass.sample_array(maps, sampler),
        None => pass.texture(fallback, sampler),
    }
}
