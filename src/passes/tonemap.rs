//! Tone mapping with the paper's exposure function `C = 1 - exp(-E * C0)` into an 8-bit sRGB
//! image (the attachment's sRGB format does the encoding). Optionally with automatic exposure
//! from the image's log-average luminance ([`ResolvePass::add_mean_log_luminance`]).
//!
//! [`ResolvePass::add_mean_log_luminance`]: super::resolve::ResolvePass::add_mean_log_luminance

use anyhow::Result;
use probelight_graph::{ImageDesc, ImageExtent, ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::PassSetup;
use super::{formats, FrameBindings};
use crate::vk::pipeline::{Pipeline, PipelineDesc};
use crate::vk::RecordCtx;

#[derive(Clone, Copy)]
pub struct TonemapPass {
    fixed: Pipeline,
    automatic: Pipeline,
}

impl TonemapPass {
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let variant = |automatic: bool| {
            setup.pipeline(&PipelineDesc {
                push_constant_bytes: 4,
                specialization: &[(0, automatic as u32)],
                ..PipelineDesc::fullscreen(
                    if automatic {
                        "tonemap (auto exposure)"
                    } else {
                        "tonemap"
                    },
                    "tonemap.frag",
                    &[formats::LDR],
                )
            })
        };
        Ok(TonemapPass {
            fixed: variant(false)?,
            automatic: variant(true)?,
        })
    }

    /// Tone-maps `hdr` (output size) into a new LDR image with `exposure`, multiplied by the
    /// automatic exposure when `mean_log_luminance` (a 1x1 image) is given.
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        hdr: &ImageHandle,
        exposure: f32,
        mean_log_luminance: Option<&ImageHandle>,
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
        let nearest = bindings.samplers.nearest;
        let mut pass = BoundPass::graphics(graph, "tonemap");
        // Without automatic exposure binding 1 is never read; the HDR image fills it.
        pass.sample(hdr, nearest)
            .sample(mean_log_luminance.unwrap_or(hdr), nearest);
        let ldr = pass.color(ldr, LoadOp::DontCare);
        let pipeline = if mean_log_luminance.is_some() {
            self.automatic
        } else {
            self.fixed
        };
        pass.draw_fullscreen(pipeline, exposure);
        ldr
    }
}
