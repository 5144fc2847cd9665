//! The SSAA resolve: the scene is shaded at `s` times the output size per axis and box-filtered
//! down here, `s x s` samples per output pixel (the contract's reconstruction filter). The same
//! box filter, at any ratio, is the glow's downsampling step. Every tap goes through
//! `sanitize_hdr` (`shaders/include/post.glsl`), so no NaN or Inf leaves this pass.

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageDesc, ImageExtent, ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::FrameBindings;
use super::PassSetup;
use crate::vk::pipeline::{draw_fullscreen, Blend, Pipeline, PipelineDesc};
use crate::vk::RecordCtx;

/// Why a supersampled frame cannot be rendered on this device.
#[derive(Debug, thiserror::Error)]
pub enum ResolveError {
    #[error(
        "--ssaa {ssaa} at {width}x{height} needs a {}x{} image, beyond this device's \
         largest render target side of {limit} (the least of maxImageDimension2D, \
         maxFramebufferWidth and maxFramebufferHeight); lower --ssaa or the output size",
        .width * .ssaa, .height * .ssaa
    )]
    ImageTooLarge {
        ssaa: u32,
        width: u32,
        height: u32,
        limit: u32,
    },
}

/// Refuses supersampled sizes the device cannot allocate (the frame does not split the image
/// into tiles). Call before declaring the frame.
pub fn check_supersampled_size(
    limits: &vk::PhysicalDeviceLimits,
    width: u32,
    height: u32,
    ssaa: u32,
) -> Result<(), ResolveError> {
    let limit = super::largest_attachment_side(limits);
    let largest = u64::from(width.max(height)) * u64::from(ssaa);
    if largest > u64::from(limit) {
        return Err(ResolveError::ImageTooLarge {
            ssaa,
            width,
            height,
            limit,
        });
    }
    Ok(())
}

#[derive(Clone, Copy)]
pub struct ResolvePass {
    average: Pipeline,
    /// The same box filter added onto what the target holds (edge-aware supersampling: the
    /// flat pixels' shading is there already).
    average_added: Pipeline,
    /// The same box filter averaging `log_luminance()` (`post.glsl`) instead of colour.
    log_luminance: Pipeline,
    format: vk::Format,
}

impl ResolvePass {
    /// A box filter writing `format` (the HDR format).
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let format = setup.hdr_format;
        let variant = |name, log_luminance: bool, blend: Blend| {
            setup.pipeline(&PipelineDesc {
                push_constant_bytes: std::mem::size_of::<[u32; 2]>() as u32,
                blend,
                specialization: &[(0, log_luminance as u32)],
                ..PipelineDesc::fullscreen(name, "resolve.frag", &[format])
            })
        };
        Ok(ResolvePass {
            average: variant("resolve", false, Blend::Replace)?,
            average_added: variant("resolve (added)", false, Blend::Additive)?,
            log_luminance: variant("log luminance", true, Blend::Replace)?,
            format,
        })
    }

    /// Resolves the supersampled `hdr` into a new output-sized image.
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        hdr: &ImageHandle,
    ) -> ImageHandle {
        self.add_box_filter(graph, bindings, "resolve", hdr, 1.0)
    }

    /// Resolves the supersampled `hdr` onto `target` (output size): `target += box(hdr)`.
    pub fn add_onto(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        hdr: &ImageHandle,
        target: ImageHandle,
    ) -> ImageHandle {
        let mut pass = BoundPass::graphics(graph, "resolve");
        pass.sample(hdr, bindings.samplers.nearest);
        let target = pass.color(target, LoadOp::Load);
        record_box_filter(pass, self.average_added);
        target
    }

    /// Declares pass `name`: `source` box-filtered into a new image of `scale` times the output
    /// size.
    pub fn add_box_filter(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        name: &str,
        source: &ImageHandle,
        scale: f32,
    ) -> ImageHandle {
        self.declare(
            graph,
            bindings,
            name,
            self.average,
            source,
            ImageExtent::OutputRelative { scale },
        )
    }

    /// Declares the mean of `log_luminance()` over `hdr` (output size) into a new 1x1 image, for
    /// automatic exposure: logs at 1/8 of the output, then averages down to 1/64 and to 1x1, so
    /// that no pixel sums more than a few thousand texels.
    pub fn add_mean_log_luminance(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        hdr: &ImageHandle,
    ) -> ImageHandle {
        let relative = |scale| ImageExtent::OutputRelative { scale };
        let logs = self.declare(
            graph,
            bindings,
            "exposure_log",
            self.log_luminance,
            hdr,
            relative(1.0 / 8.0),
        );
        let coarse = self.declare(
            graph,
            bindings,
            "exposure_mean_64",
            self.average,
            &logs,
            relative(1.0 / 64.0),
        );
        let single = ImageExtent::Absolute {
            width: 1,
            height: 1,
        };
        self.declare(
            graph,
            bindings,
            "exposure_mean",
            self.average,
            &coarse,
            single,
        )
    }

    /// Declares pass `name`: `pipeline` box-filters `source` into a new image of `extent`.
    fn declare(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        name: &str,
        pipeline: Pipeline,
        source: &ImageHandle,
        extent: ImageExtent,
    ) -> ImageHandle {
        let target = graph.create_image(
            name,
            ImageDesc {
                format: self.format,
                extent,
                layers: 1,
                mip_levels: 1,
            },
        );
        let mut pass = BoundPass::graphics(graph, name);
        pass.sample(source, bindings.samplers.nearest);
        let target = pass.color(target, LoadOp::DontCare);
        record_box_filter(pass, pipeline);
        target
    }
}

/// Records `pipeline`'s box filter of the pass's one sampled image over its whole attachment
/// (the attachment's size is a push constant).
fn record_box_filter(pass: BoundPass<'_>, pipeline: Pipeline) {
    pass.record(move |rec, descriptors| {
        let target_size = [rec.render_extent.width, rec.render_extent.height];
        draw_fullscreen(rec, &pipeline, descriptors, Some(&target_size));
    });
}
