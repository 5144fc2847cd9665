//! Copies the frame's final image into a host-visible buffer the graph imports (a sink: the
//! graph keeps every pass that leads here and culls the rest).

use anyhow::Result;
use ash::vk;
use probelight_graph::{BufferDesc, ImageHandle, PassKind, RenderGraph};

use crate::vk::{Buffer, Context, RecordCtx};

/// A host-visible buffer of `bytes` for a readback to copy into (`name` for the debugger).
pub fn host_buffer(ctx: &Context, name: &str, bytes: u64) -> Result<Buffer> {
    Buffer::new(
        ctx,
        name,
        bytes,
        vk::BufferUsageFlags::TRANSFER_DST,
        gpu_allocator::MemoryLocation::GpuToCpu,
    )
}

/// Declares the copy of `image` (width x height, one layer) into `buffer`, an imported buffer of
/// `size` bytes.
pub fn add(
    graph: &mut RenderGraph<RecordCtx>,
    image: &ImageHandle,
    buffer_size: u64,
) -> probelight_graph::ResourceId {
    let buffer = graph.import_buffer("readback", BufferDesc { size: buffer_size });
    let buffer_id = buffer.id();
    let mut pass = graph.add_pass("readback", PassKind::Transfer);
    pass.read_transfer(image);
    pass.write_buffer(
        buffer,
        vk::PipelineStageFlags2::COPY,
        vk::AccessFlags2::TRANSFER_WRITE,
    );
    let image_id = image.id();
    pass.execute(move |rec: &mut RecordCtx| {
        let extent = rec.image_extent(image_id);
        let region = vk::BufferImageCopy::default()
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: vk::ImageAspectFlags::COLOR,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D {
                width: extent.width,
                height: extent.height,
                depth: 1,
            });
        unsafe {
            rec.device.cmd_copy_image_to_buffer(
                rec.cmd,
                rec.image(image_id),
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                rec.buffer(buffer_id),
                &[region],
            )
        };
    });
    buffer_id
}
