//! Tone mapping with the paper's exposure function `C = 1 - exp(-E * C0)` into an 8-bit sRGB
//! image (the attachment's sRGB format does the encoding).

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageDesc, ImageExtent, ImageHandle, LoadOp, PassKind, RenderGraph};

use super::{formats, FrameBindings};
use crate::vk::pipeline::{bind, push_constants, Blend, Descriptor, Pipeline, PipelineDesc, VertexInput};
use crate::vk::{Context, RecordCtx};

#[derive(Clone, Copy)]
pub struct TonemapPass {
    pipeline: Pipeline,
}

impl TonemapPass {
    pub fn new(ctx: &Context) -> Result<Self> {
        let pipeline = Pipeline::new(
            ctx,
            &PipelineDesc {
                name: "tonemap",
                vertex_shader: "fullscreen.vert",
                fragment_shader: Some("tonemap.frag"),
                bindings: &[(vk::DescriptorType::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT)],
                push_constant_bytes: 4,
                vertex_input: VertexInput::None,
                color_formats: &[formats::LDR],
                depth_format: None,
                depth_compare: None,
                depth_write: false,
                blend: Blend::Replace,
                depth_bias: None,
                specialization: &[],
            },
        )?;
        Ok(TonemapPass { pipeline })
    }

    pub fn destroy(&self, ctx: &Context) {
        self.pipeline.destroy(ctx);
    }

    /// Tone-maps `hdr` (output size) into a new LDR image.
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        hdr: &ImageHandle,
        exposure: f32,
    ) -> ImageHandle {
        let ldr = graph.create_image(
            "ldr",
            ImageDesc {
                format: formats::LDR,
                extent: ImageExtent::OutputRelative { scale: 1.0 },
                layers: 1,
                mip_levels: 1,
            },
        );
        let mut pass = graph.add_pass("tonemap", PassKind::Graphics);
        pass.read_sampled(hdr, vk::PipelineStageFlags2::FRAGMENT_SHADER);
        let ldr = pass.write_color(ldr, LoadOp::DontCare);
        let pipeline = self.pipeline;
        let hdr_id = hdr.id();
        let sampler = bindings.samplers.nearest;
        pass.execute(move |rec: &mut RecordCtx| {
            rec.set_full_viewport();
            bind(&rec.device, &rec.push_descriptor, rec.cmd, &pipeline, &[Descriptor::Sampled(rec.view(hdr_id), sampler)]);
            push_constants(&rec.device, rec.cmd, &pipeline, &exposure);
            unsafe { rec.device.cmd_draw(rec.cmd, 3, 1, 0, 0) };
        });
        ldr
    }
}
