//! The environment pass: writes every pixel of the HDR target once, before the lights add to
//! it. Background pixels (no geometry in the G-buffer) get the map itself; geometry pixels get
//! the environment's reflection the G-buffer pass computed for glossy surfaces. Neither is lit
//! again (the paper's fourth G-buffer target).

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageDesc, ImageExtent, ImageHandle, LoadOp, PassKind, RenderGraph};

use super::gbuffer::GBuffer;
use super::FrameBindings;
use crate::vk::pipeline::{
    draw_fullscreen, Blend, Descriptor, Pipeline, PipelineDesc, Pipelines, VertexInput,
};
use crate::vk::{Context, RecordCtx};

#[derive(Clone, Copy)]
pub struct EnvironmentPass {
    pipeline: Pipeline,
}

impl EnvironmentPass {
    pub fn new(ctx: &Context, pipelines: &mut Pipelines, hdr_format: vk::Format) -> Result<Self> {
        let pipeline = pipelines.get(
            ctx,
            &PipelineDesc {
                name: "environment",
                vertex_shader: "fullscreen.vert",
                fragment_shader: Some("environment.frag"),
                push_constant_bytes: 0,
                vertex_input: VertexInput::None,
                color_formats: &[hdr_format],
                depth_format: None,
                depth_compare: None,
                depth_write: false,
                blend: Blend::Replace,
                depth_bias: None,
                specialization: &[],
            },
        )?;
        Ok(EnvironmentPass { pipeline })
    }

    /// Creates the HDR target (`scale` times the output, as the G-buffer) and fills it.
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        gbuffer: &GBuffer,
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
        let mut pass = graph.add_pass("environment", PassKind::Graphics);
        let fragment = vk::PipelineStageFlags2::FRAGMENT_SHADER;
        pass.read_sampled(&gbuffer.depth, fragment);
        pass.read_sampled(&gbuffer.reflection, fragment);
        // Every pixel is written, so the old contents do not matter.
        let hdr = pass.write_color(hdr, LoadOp::DontCare);
        let pipeline = self.pipeline;
        let bindings = *bindings;
        let (depth, reflection) = (gbuffer.depth.id(), gbuffer.reflection.id());
        pass.execute(move |rec: &mut RecordCtx| {
            let nearest = bindings.samplers.nearest;
            draw_fullscreen(
                rec,
                &pipeline,
                &[
                    Descriptor::Uniform(bindings.frame),
                    Descriptor::Sampled(bindings.environment, bindings.samplers.linear),
                    Descriptor::Sampled(rec.view(depth), nearest),
                    Descriptor::Sampled(rec.view(reflection), nearest),
                ],
                None::<&()>,
            );
        });
        hdr
    }
}
