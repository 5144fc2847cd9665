//! Light-batch passes: ceil(N / K) fullscreen passes, each shading K lights from the G-buffer
//! and the shadow-map array and adding them into the HDR target. A far-plane triangle with a
//! GREATER depth test against the read-only G-buffer depth skips background pixels.

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageHandle, LoadOp, PassKind, RenderGraph};

use super::gbuffer::GBuffer;
use super::{formats, FrameBindings};
use crate::vk::pipeline::{bind, push_constants, Blend, Descriptor, Pipeline, PipelineDesc, VertexInput};
use crate::vk::{Context, RecordCtx};

#[repr(C)]
#[derive(Clone, Copy)]
struct BatchConstants {
    first: u32,
    count: u32,
}

#[derive(Clone, Copy)]
pub struct LightBatchPass {
    shadowed: Pipeline,
    unshadowed: Pipeline,
}

impl LightBatchPass {
    pub fn new(ctx: &Context, hdr_format: vk::Format) -> Result<Self> {
        let sampled = (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT);
        let variant = |shadows: bool| {
            Pipeline::new(
                ctx,
                &PipelineDesc {
                    name: if shadows { "light_batch" } else { "light_batch (no shadows)" },
                    vertex_shader: "fullscreen.vert",
                    fragment_shader: Some("light_batch.frag"),
                    bindings: &[
                        (vk::DescriptorType::UNIFORM_BUFFER, vk::ShaderStageFlags::FRAGMENT),
                        sampled,
                        sampled,
                        sampled,
                        sampled,
                        (vk::DescriptorType::STORAGE_BUFFER, vk::ShaderStageFlags::FRAGMENT),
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
                    specialization: &[(0, shadows)],
                },
            )
        };
        Ok(LightBatchPass {
            shadowed: variant(true)?,
            unshadowed: variant(false)?,
        })
    }

    pub fn destroy(&self, ctx: &Context) {
        self.shadowed.destroy(ctx);
        self.unshadowed.destroy(ctx);
    }

    /// Declares ceil(light_count / batch) passes adding into `hdr`. `shadow_maps` is the shadow
    /// pass's output, or, with shadows off, `fallback_shadow_map` (a constant image that is never
    /// sampled but keeps the descriptor valid).
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        gbuffer: &GBuffer,
        shadow_maps: Option<&ImageHandle>,
        fallback_shadow_map: vk::ImageView,
        mut hdr: ImageHandle,
        batch: u32,
    ) -> ImageHandle {
        let batch = batch.max(1);
        let passes = bindings.light_count.div_ceil(batch);
        for index in 0..passes {
            let first = index * batch;
            let count = batch.min(bindings.light_count - first);
            let name = format!("light_batch_{index}");
            let mut pass = graph.add_pass(&name, PassKind::Graphics);
            pass.read_depth(&gbuffer.depth);
            let fragment = vk::PipelineStageFlags2::FRAGMENT_SHADER;
            pass.read_sampled(&gbuffer.depth, fragment);
            pass.read_sampled(&gbuffer.albedo_metallic, fragment);
            pass.read_sampled(&gbuffer.normal_roughness, fragment);
            if let Some(maps) = shadow_maps {
                pass.read_sampled(maps, fragment);
            }
            hdr = pass.write_color(hdr, LoadOp::Load);
            let ids = (
                gbuffer.depth.id(),
                gbuffer.albedo_metallic.id(),
                gbuffer.normal_roughness.id(),
                shadow_maps.map(|m| m.id()),
            );
            let pipeline = if shadow_maps.is_some() { self.shadowed } else { self.unshadowed };
            let bindings = *bindings;
            pass.execute(move |rec: &mut RecordCtx| {
                let nearest = bindings.samplers.nearest;
                let shadow_view = ids.3.map_or(fallback_shadow_map, |id| rec.view(id));
                rec.set_full_viewport();
                bind(
                    &rec.device,
                    &rec.push_descriptor,
                    rec.cmd,
                    &pipeline,
                    &[
                        Descriptor::Uniform(bindings.frame),
                        Descriptor::Sampled(rec.view(ids.0), nearest),
                        Descriptor::Sampled(rec.view(ids.1), nearest),
                        Descriptor::Sampled(rec.view(ids.2), nearest),
                        Descriptor::Sampled(shadow_view, bindings.samplers.shadow),
                        Descriptor::Storage(bindings.lights),
                        Descriptor::Sampled(bindings.environment, bindings.samplers.linear),
                    ],
                );
                push_constants(&rec.device, rec.cmd, &pipeline, &BatchConstants { first, count });
                unsafe { rec.device.cmd_draw(rec.cmd, 3, 1, 0, 0) };
            });
        }
        hdr
    }
}
