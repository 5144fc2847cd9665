//! The environment behind the scene, drawn only where the G-buffer has no geometry and never
//! lit. It is the first writer of the HDR target, which it clears.

use anyhow::Result;
use ash::vk;
use probelight_graph::{ClearValue, ImageDesc, ImageExtent, ImageHandle, LoadOp, PassKind, RenderGraph};

use super::{FrameBindings};
use crate::vk::pipeline::{bind, Blend, Descriptor, Pipeline, PipelineDesc, VertexInput};
use crate::vk::{Context, RecordCtx};

#[derive(Clone, Copy)]
pub struct BackgroundPass {
    pipeline: Pipeline,
}

impl BackgroundPass {
    pub fn new(ctx: &Context, hdr_format: vk::Format, depth_format: vk::Format) -> Result<Self> {
        let pipeline = Pipeline::new(
            ctx,
            &PipelineDesc {
                name: "background",
                vertex_shader: "fullscreen.vert",
                fragment_shader: Some("background.frag"),
                bindings: &[
                    (vk::DescriptorType::UNIFORM_BUFFER, vk::ShaderStageFlags::FRAGMENT),
                    (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT),
                ],
                push_constant_bytes: 0,
                vertex_input: VertexInput::None,
                color_formats: &[hdr_format],
                depth_format: Some(depth_format),
                // The triangle lies on the far plane: it passes only where depth is still clear.
                depth_compare: Some(vk::CompareOp::LESS_OR_EQUAL),
                depth_write: false,
                blend: Blend::Replace,
                depth_bias: None,
                specialization: &[],
            },
        )?;
        Ok(BackgroundPass { pipeline })
    }

    pub fn destroy(&self, ctx: &Context) {
        self.pipeline.destroy(ctx);
    }

    /// Creates the HDR target (same size as `depth`) and draws the environment into it.
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        depth: &ImageHandle,
        hdr_format: vk::Format,
        scale: f32,
    ) -> ImageHandle {
        let hdr = graph.create_image(
            "hdr",
            ImageDesc {
                format: hdr_format,
                extent: ImageExtent::OutputRelative { scale },
                layers: 1,
                mip_levels: 1,
            },
        );
        let mut pass = graph.add_pass("background", PassKind::Graphics);
        pass.read_depth(depth);
        let hdr = pass.write_color(hdr, LoadOp::Clear(ClearValue::Color([0.0; 4])));
        let pipeline = self.pipeline;
        let bindings = *bindings;
        pass.execute(move |rec: &mut RecordCtx| {
            rec.set_full_viewport();
            bind(
                &rec.device,
                &rec.push_descriptor,
                rec.cmd,
                &pipeline,
                &[
                    Descriptor::Uniform(bindings.frame),
                    Descriptor::Sampled(bindings.environment, bindings.samplers.linear),
                ],
            );
            unsafe { rec.device.cmd_draw(rec.cmd, 3, 1, 0, 0) };
        });
        hdr
    }
}
