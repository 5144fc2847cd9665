//! Light-batch passes: ceil(N / K) fullscreen passes, each shading K lights from the G-buffer
//! and its batch's shadow-map array and adding them into the HDR target. A far-plane triangle with a
//! GREATER depth test against the read-only G-buffer depth skips background pixels.

use std::ops::Range;

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageHandle, LoadOp, PassKind, RenderGraph};

use super::gbuffer::{GBuffer, GBufferLayout};
use super::{formats, FrameBindings};
use crate::vk::pipeline::{
    draw_fullscreen, Blend, Descriptor, Pipeline, PipelineDesc, VertexInput,
};
use crate::vk::{Context, RecordCtx};

#[repr(C)]
#[derive(Clone, Copy)]
struct BatchConstants {
    first: u32,
    count: u32,
}

/// One pipeline per (shadows on/off) x (G-buffer layout), from specialization constants.
#[derive(Clone, Copy)]
pub struct LightBatchPass {
    variants: [Pipeline; 4],
}

fn variant_index(shadows: bool, layout: GBufferLayout) -> usize {
    shadows as usize * 2 + (layout == GBufferLayout::Paper) as usize
}

impl LightBatchPass {
    pub fn new(ctx: &Context, hdr_format: vk::Format) -> Result<Self> {
        let sampled = (
            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            vk::ShaderStageFlags::FRAGMENT,
        );
        let variant = |shadows: bool, layout: GBufferLayout| {
            Pipeline::new(
                ctx,
                &PipelineDesc {
                    name: &format!("light_batch (shadows {shadows}, {layout:?} G-buffer)"),
                    vertex_shader: "fullscreen.vert",
                    fragment_shader: Some("light_batch.frag"),
                    bindings: &[
                        (
                            vk::DescriptorType::UNIFORM_BUFFER,
                            vk::ShaderStageFlags::FRAGMENT,
                        ),
                        sampled,
                        sampled,
                        sampled,
                        sampled,
                        (
                            vk::DescriptorType::STORAGE_BUFFER,
                            vk::ShaderStageFlags::FRAGMENT,
                        ),
                        sampled,
                        sampled,
                    ],
                    push_constant_bytes: std::mem::size_of::<BatchConstants>() as u32,
                    vertex_input: VertexInput::None,
                    color_formats: &[hdr_format],
                    depth_format: Some(formats::DEPTH),
                    depth_compare: Some(vk::CompareOp::GREATER),
                    depth_write: false,
                    blend: Blend::Additive,
                    depth_bias: None,
                    specialization: &[(0, shadows), (1, layout == GBufferLayout::Paper)],
                },
            )
        };
        let (lean, paper) = (GBufferLayout::Lean, GBufferLayout::Paper);
        Ok(LightBatchPass {
            variants: [
                variant(false, lean)?,
                variant(false, paper)?,
                variant(true, lean)?,
                variant(true, paper)?,
            ],
        })
    }

    pub fn destroy(&self, ctx: &Context) {
        for pipeline in &self.variants {
            pipeline.destroy(ctx);
        }
    }

    /// Declares the light-batch pass of `lights`, adding into `hdr`. `shadow_maps` is the
    /// batch's shadow-map array, or, with shadows off, `fallback_shadow_map` (a constant image
    /// that is never sampled but keeps the descriptor valid).
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        gbuffer: &GBuffer,
        shadow_maps: Option<&ImageHandle>,
        fallback_shadow_map: vk::ImageView,
        hdr: ImageHandle,
        lights: Range<u32>,
        batch_index: u32,
    ) -> ImageHandle {
        let pipeline = self.variants[variant_index(shadow_maps.is_some(), gbuffer.layout)];
        let mut pass = graph.add_pass(&format!("light_batch_{batch_index}"), PassKind::Graphics);
        pass.read_depth(&gbuffer.depth);
        let fragment = vk::PipelineStageFlags2::FRAGMENT_SHADER;
        let reads = [
            Some(&gbuffer.depth),
            Some(&gbuffer.albedo_metallic),
            Some(&gbuffer.normal_roughness),
            shadow_maps,
            gbuffer.position.as_ref(),
        ];
        for image in reads.into_iter().flatten() {
            pass.read_sampled(image, fragment);
        }
        let hdr = pass.write_color(hdr, LoadOp::Load);
        let depth = gbuffer.depth.id();
        let albedo = gbuffer.albedo_metallic.id();
        let normal = gbuffer.normal_roughness.id();
        let shadows = shadow_maps.map(|m| m.id());
        // The lean layout has no position target; binding 7 then gets the depth image,
        // which the shader (PAPER_LAYOUT = false) never reads.
        let position = gbuffer.position.as_ref().map_or(depth, |p| p.id());
        let bindings = *bindings;
        let constants = BatchConstants {
            first: lights.start,
            count: lights.len() as u32,
        };
        pass.execute(move |rec: &mut RecordCtx| {
            let nearest = bindings.samplers.nearest;
            let shadow_view = shadows.map_or(fallback_shadow_map, |id| rec.array_view(id));
            draw_fullscreen(
                rec,
                &pipeline,
                &[
                    Descriptor::Uniform(bindings.frame),
                    Descriptor::Sampled(rec.view(depth), nearest),
                    Descriptor::Sampled(rec.view(albedo), nearest),
                    Descriptor::Sampled(rec.view(normal), nearest),
                    Descriptor::Sampled(shadow_view, bindings.samplers.shadow),
                    Descriptor::Storage(bindings.lights),
                    Descriptor::Sampled(bindings.environment, bindings.samplers.linear),
                    Descriptor::Sampled(rec.view(position), nearest),
                ],
                Some(&constants),
            );
        });
        hdr
    }
}
