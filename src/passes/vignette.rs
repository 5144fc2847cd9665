//! A vignette: the HDR image darkened toward the corners (`shaders/vignette.frag`).

use anyhow::Result;
use probelight_graph::{ImageDesc, ImageExtent, ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::{FrameBindings, PassSetup};
use crate::vk::pipeline::{Pipeline, PipelineDesc};
use crate::vk::RecordCtx;

pub struct VignettePass {
    pipeline: Pipeline,
    format: ash::vk::Format,
}

impl VignettePass {
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let format = setup.hdr_format;
        let pipeline = setup.pipeline(&PipelineDesc {
            push_constant_bytes: 4,
            ..PipelineDesc::fullscreen("vignette", "vignette.frag", &[format])
        })?;
        Ok(VignettePass { pipeline, format })
    }

    /// `hdr` (output size) darkened toward the corners by `strength`, as a new image (or into
    /// `into`, an output-sized image).
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        hdr: &ImageHandle,
        strength: f32,
        into: Option<ImageHandle>,
    ) -> ImageHandle {
        let target = into.unwrap_or_else(|| {
            graph.create_image(
                "vignetted",
                ImageDesc {
                    format: self.format,
                    extent: ImageExtent::OutputRelative { scale: 1.0 },
                    layers: 1,
                    mip_levels: 1,
                },
            )
        });
        let mut pass = BoundPass::graphics(graph, "vignette");
        pass.sample(hdr, bindings.samplers.nearest); // binding 0: the read and its descriptor
        let target = pass.color(target, LoadOp::DontCare);
        pass.draw_fullscreen(self.pipeline, strength);
        target
    }
}
