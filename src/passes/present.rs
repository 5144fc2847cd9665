//! Presenting to a window: the tone-mapped image is blitted into the swapchain image, which the
//! graph imports (the blit converts between the two formats' channel order and encoding).

use ash::vk;
use probelight_graph::{ImageDesc, ImageHandle, ImageState, PassKind, RenderGraph, ResourceId};

use crate::vk::RecordCtx;

/// Imports the swapchain image (output size, `format`) and declares the blit of `ldr` into it.
/// Returns the id to bind the acquired image to and the written handle, for `present`.
pub fn add(
    graph: &mut RenderGraph<RecordCtx>,
    ldr: &ImageHandle,
    format: vk::Format,
) -> (ResourceId, ImageHandle) {
    // The image was acquired with a fence the host waited on: nothing to wait for, and its old
    // contents are overwritten.
    let swapchain = graph.import_image(
        "swapchain",
        ImageDesc::output_relative(format, 1.0),
        ImageState::UNDEFINED,
        ImageState {
            layout: vk::ImageLayout::PRESENT_SRC_KHR,
            stage: vk::PipelineStageFlags2::NONE,
            access: vk::AccessFlags2::NONE,
        },
    );
    let swapchain_id = swapchain.id();
    let mut pass = graph.add_pass("blit to swapchain", PassKind::Transfer);
    pass.read_transfer(ldr);
    let source_id = ldr.id();
    let swapchain = pass.write_transfer(swapchain);
    pass.execute(move |rec: &mut RecordCtx| {
        let extent = rec.image_extent(swapchain_id);
        let corner = vk::Offset3D {
            x: extent.width as i32,
            y: extent.height as i32,
            z: 1,
        };
        let layers = vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        };
        let region = vk::ImageBlit::default()
            .src_subresource(layers)
            .src_offsets([vk::Offset3D::default(), corner])
            .dst_subresource(layers)
            .dst_offsets([vk::Offset3D::default(), corner]);
        unsafe {
            rec.device.cmd_blit_image(
                rec.cmd,
                rec.image(source_id),
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                rec.image(swapchain_id),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
                vk::Filter::NEAREST,
            )
        };
    });
    (swapchain_id, swapchain)
}
