//! The SSAA resolve: the scene is shaded at `s` times the output size per axis and box-filtered
//! down here, `s x s` samples per output pixel (the contract's reconstruction filter). The same
//! box filter, at any ratio, is the glow's downsampling step. Every tap goes through
//! `sanitize_hdr` (`shaders/include/post.glsl`), so no NaN or Inf leaves this pass.

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageDesc, ImageExtent, ImageHandle, LoadOp, PassKind, RenderGraph};

use super::FrameBindings;
use crate::vk::pipeline::{bind, push_constants, Blend, Descriptor, Pipeline, PipelineDesc, VertexInput};
use crate::vk::{Context, RecordCtx};

/// Why a supersampled frame cannot be rendered on this device.
#[derive(Debug, thiserror::Error)]
pub enum ResolveError {
    #[error(
        "--ssaa {ssaa} at {width}x{height} needs a {}x{} image, beyond this device's \
         maxImageDimension2D of {limit}; lower --ssaa or the output size",
        .width * .ssaa, .height * .ssaa
    )]
    ImageTooLarge { ssaa: u32, width: u32, height: u32, limit: u32 },
}

/// Refuses supersampled sizes the device cannot allocate (the frame does not split the image
/// into tiles). Call before declaring the frame.
pub fn check_supersampled_size(
    limits: &vk::PhysicalDeviceLimits,
    width: u32,
    height: u32,
    ssaa: u32,
) -> Result<(), ResolveError> {
    let limit = limits.max_image_dimension2_d;
    let largest = u64::from(width.max(height)) * u64::from(ssaa);
    if largest > u64::from(limit) {
        return Err(ResolveError::ImageTooLarge { ssaa, width, height, limit });
    }
    Ok(())
}

#[derive(Clone, Copy)]
pub struct ResolvePass {
    pipeline: Pipeline,
    format: vk::Format,
}

impl ResolvePass {
    /// A box filter writing `format` (the HDR format).
    pub fn new(ctx: &Context, format: vk::Format) -> Result<Self> {
        let pipeline = Pipeline::new(
            ctx,
            &PipelineDesc {
                name: "resolve",
                vertex_shader: "fullscreen.vert",
                fragment_shader: Some("resolve.frag"),
                bindings: &[(vk::DescriptorType::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT)],
                push_constant_bytes: std::mem::size_of::<[u32; 2]>() as u32,
                vertex_input: VertexInput::None,
                color_formats: &[format],
                depth_format: None,
                depth_compare: None,
                depth_write: false,
                blend: Blend::Replace,
                depth_bias: None,
                specialization: &[],
            },
        )?;
        Ok(ResolvePass { pipeline, format })
    }

    pub fn destroy(&self, ctx: &Context) {
        self.pipeline.destroy(ctx);
    }

    /// Resolves the supersampled `hdr` into a new output-sized image.
    pub fn add(&self, graph: &mut RenderGraph<RecordCtx>, bindings: &FrameBindings, hdr: &ImageHandle) -> ImageHandle {
        self.add_box_filter(graph, bindings, "resolve", hdr, 1.0)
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
        let target = graph.create_image(
            name,
            ImageDesc {
                format: self.format,
                extent: ImageExtent::OutputRelative { scale },
                layers: 1,
                mip_levels: 1,
            },
        );
        let mut pass = graph.add_pass(name, PassKind::Graphics);
        pass.read_sampled(source, vk::PipelineStageFlags2::FRAGMENT_SHADER);
        let target = pass.write_color(target, LoadOp::DontCare);
        let pipeline = self.pipeline;
        let source_id = source.id();
        let sampler = bindings.samplers.nearest;
        pass.execute(move |rec: &mut RecordCtx| {
            rec.set_full_viewport();
            bind(&rec.device, &rec.push_descriptor, rec.cmd, &pipeline, &[Descriptor::Sampled(rec.view(source_id), sampler)]);
            let target_size = [rec.render_extent.width, rec.render_extent.height];
            push_constants(&rec.device, rec.cmd, &pipeline, &target_size);
            unsafe { rec.device.cmd_draw(rec.cmd, 3, 1, 0, 0) };
        });
        target
    }
}
