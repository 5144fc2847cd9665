//! The environment pass: writes every pixel of the HDR target once, before the lights add to
//! it. Background pixels (no geometry in the G-buffer) get the map itself; geometry pixels get
//! the environment's reflection the G-buffer pass computed for glossy surfaces. Neither is lit
//! again (the paper's fourth G-buffer target).

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageDesc, ImageExtent, ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::gbuffer::GBuffer;
use super::FrameBindings;
use super::PassSetup;
use crate::vk::pipeline::{Pipeline, PipelineDesc};
use crate::vk::RecordCtx;

#[derive(Clone, Copy)]
pub struct EnvironmentPass {
    pipeline: Pipeline,
}

impl EnvironmentPass {
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let hdr_format = setup.hdr_format;
        let pipeline = setup.pipeline(&PipelineDesc {
            ..PipelineDesc::fullscreen("environment", "environment.frag", &[hdr_format])
        })?;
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
        let nearest = bindings.samplers.nearest;
        let mut pass = BoundPass::graphics(graph, "environment");
        pass.uniform(bindings.frame)
            .texture(bindings.environment, bindings.samplers.linear)
            .sample(&gbuffer.depth, nearest)
            .sample(&gbuffer.reflection, nearest);
        // Every pixel is written, so the old contents do not matter.
        let hdr = pass.color(hdr, LoadOp::DontCare);
        pass.draw_fullscreen(self.pipeline, ());
        hdr
    }
}
