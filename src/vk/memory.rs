//! Buffers and images with their memory (gpu-allocator), and uploads through a staging buffer.

use anyhow::{Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::context::Context;

/// A buffer and the memory it is bound to.
pub struct Buffer {
    pub buffer: vk::Buffer,
    pub size: u64,
    allocation: Option<Allocation>,
}

impl Buffer {
    pub fn new(
        ctx: &Context,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Self> {
        let size = size.max(4);
        let buffer = unsafe {
            ctx.device.create_buffer(
                &vk::BufferCreateInfo::default()
                    .size(size)
                    .usage(usage)
                    .sharing_mode(vk::SharingMode::EXCLUSIVE),
                None,
            )?
        };
        let requirements = unsafe { ctx.device.get_buffer_memory_requirements(buffer) };
        let allocation = ctx
            .allocator
            .lock()
            .expect("allocator lock")
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear: true,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .with_context(|| format!("cannot allocate {size} bytes for buffer '{name}'"))?;
        unsafe {
            ctx.device
                .bind_buffer_memory(buffer, allocation.memory(), allocation.offset())?
        };
        ctx.set_name(buffer, name);
        Ok(Buffer {
            buffer,
            size,
            allocation: Some(allocation),
        })
    }

    /// A host-visible buffer filled with `bytes`.
    pub fn with_data(
        ctx: &Context,
        name: &str,
        bytes: &[u8],
        usage: vk::BufferUsageFlags,
    ) -> Result<Self> {
        let mut buffer = Buffer::new(
            ctx,
            name,
            bytes.len() as u64,
            usage,
            MemoryLocation::CpuToGpu,
        )?;
        buffer.mapped_mut()[..bytes.len()].copy_from_slice(bytes);
        Ok(buffer)
    }

    pub fn mapped(&self) -> &[u8] {
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .expect("buffer is host visible")
    }

    pub fn mapped_mut(&mut self) -> &mut [u8] {
        self.allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .expect("buffer is host visible")
    }

    pub fn destroy(&mut self, ctx: &Context) {
        if let Some(allocation) = self.allocation.take() {
            unsafe { ctx.device.destroy_buffer(self.buffer, None) };
            let _ = ctx
                .allocator
                .lock()
                .expect("allocator lock")
                .free(allocation);
        }
    }
}

/// A host-visible buffer of records that shaders read as texels of four 32-bit words
/// (`usamplerBuffer`, `RGBA32_UINT`, `shaders/include/lights.glsl`). A texel buffer rather
/// than a storage buffer: llvmpipe loads a storage buffer lane by lane and word by word, with
/// a branch per lane, where a texel fetch is one gather; the light batch spent a third of its
/// time loading the lights' records (`tools/accuracy_report.md`, "Records as texel buffers").
pub struct TexelBuffer {
    pub buffer: Buffer,
    pub view: vk::BufferView,
}

impl TexelBuffer {
    /// `bytes` (a multiple of 16, at least one texel) in a new buffer and its view.
    pub fn with_data(ctx: &Context, name: &str, bytes: &[u8]) -> Result<Self> {
        debug_assert!(
            bytes.len().is_multiple_of(16) && !bytes.is_empty(),
            "{name}: {}",
            bytes.len()
        );
        let usage = vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
        let mut buffer = Buffer::with_data(ctx, name, bytes, usage)?;
        let view = unsafe {
            ctx.device.create_buffer_view(
                &vk::BufferViewCreateInfo::default()
                    .buffer(buffer.buffer)
                    .format(vk::Format::R32G32B32A32_UINT)
                    .range(vk::WHOLE_SIZE),
                None,
            )
        };
        match view {
            Ok(view) => Ok(TexelBuffer { buffer, view }),
            Err(e) => {
                buffer.destroy(ctx);
                Err(e).with_context(|| format!("cannot create a texel view of buffer '{name}'"))
            }
        }
    }

    /// Writes `bytes` at the start (the GPU done with the buffer), into a larger buffer if
    /// they do not fit.
    pub fn overwrite(&mut self, ctx: &Context, name: &str, bytes: &[u8]) -> Result<()> {
        if bytes.len() as u64 <= self.buffer.size {
            self.buffer.mapped_mut()[..bytes.len()].copy_from_slice(bytes);
        } else {
            let larger = TexelBuffer::with_data(ctx, name, bytes)?;
            std::mem::replace(self, larger).destroy(ctx);
        }
        Ok(())
    }

    pub fn destroy(&mut self, ctx: &Context) {
        if self.view != vk::BufferView::null() {
            unsafe { ctx.device.destroy_buffer_view(self.view, None) };
            self.view = vk::BufferView::null();
        }
        self.buffer.destroy(ctx);
    }
}

/// A 2D (array) image with its own memory and a view of all its layers.
pub struct Image {
    pub image: vk::Image,
    pub view: vk::ImageView,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    allocation: Option<Allocation>,
}

impl Image {
    pub fn new(
        ctx: &Context,
        name: &str,
        format: vk::Format,
        extent: vk::Extent2D,
        layers: u32,
        usage: vk::ImageUsageFlags,
    ) -> Result<Self> {
        Image::with_mip_levels(ctx, name, format, extent, layers, 1, usage, false)
    }

    /// Like [`Image::new`], with a `TYPE_2D_ARRAY` view even for one layer (for shaders that
    /// sample an array of any length, and for layered rendering into it).
    pub fn array(
        ctx: &Context,
        name: &str,
        format: vk::Format,
        extent: vk::Extent2D,
        layers: u32,
        usage: vk::ImageUsageFlags,
    ) -> Result<Self> {
        Image::with_mip_levels(ctx, name, format, extent, layers, 1, usage, true)
    }

    #[allow(clippy::too_many_arguments)]
    fn with_mip_levels(
        ctx: &Context,
        name: &str,
        format: vk::Format,
        extent: vk::Extent2D,
        layers: u32,
        mip_levels: u32,
        usage: vk::ImageUsageFlags,
        array_view: bool,
    ) -> Result<Self> {
        let info = image_create_info(format, extent, layers, usage).mip_levels(mip_levels);
        let image = unsafe { ctx.device.create_image(&info, None)? };
        let requirements = unsafe { ctx.device.get_image_memory_requirements(image) };
        let allocation = ctx
            .allocator
            .lock()
            .expect("allocator lock")
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location: MemoryLocation::GpuOnly,
                linear: false,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .with_context(|| format!("cannot allocate image '{name}'"))?;
        unsafe {
            ctx.device
                .bind_image_memory(image, allocation.memory(), allocation.offset())?
        };
        let view = if array_view {
            create_array_view(ctx, image, format, layers, mip_levels)?
        } else {
            create_view(ctx, image, format, layers, mip_levels)?
        };
        ctx.set_name(image, name);
        ctx.set_name(view, name);
        Ok(Image {
            image,
            view,
            format,
            extent,
            allocation: Some(allocation),
        })
    }

    /// A sampled, single-layer image filled with `texels` (tightly packed) through a staging
    /// buffer; left in `READ_ONLY_OPTIMAL`.
    pub fn with_data(
        ctx: &Context,
        name: &str,
        format: vk::Format,
        extent: vk::Extent2D,
        texels: &[u8],
    ) -> Result<Self> {
        Image::with_mips(ctx, name, format, extent, &[texels])
    }

    /// Like [`Image::with_data`] with a whole mip chain: `levels[i]` holds mip level i
    /// (`extent >> i`, at least 1 x 1).
    pub fn with_mips(
        ctx: &Context,
        name: &str,
        format: vk::Format,
        extent: vk::Extent2D,
        levels: &[&[u8]],
    ) -> Result<Self> {
        let image = Image::with_mip_levels(
            ctx,
            name,
            format,
            extent,
            1,
            levels.len() as u32,
            vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            false,
        )?;
        let mut staging = Buffer::with_data(
            ctx,
            &format!("{name} (staging)"),
            &levels.concat(),
            vk::BufferUsageFlags::TRANSFER_SRC,
        )?;
        let result = ctx.run_commands(|cmd| unsafe {
            let range = vk::ImageSubresourceRange {
                level_count: levels.len() as u32,
                ..color_range(1)
            };
            let to_transfer = [vk::ImageMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::NONE)
                .dst_stage_mask(vk::PipelineStageFlags2::COPY)
                .dst_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                .old_layout(vk::ImageLayout::UNDEFINED)
                .new_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
                .image(image.image)
                .subresource_range(range)];
            ctx.device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&to_transfer),
            );
            let mut offset = 0;
            let regions: Vec<_> = levels
                .iter()
                .enumerate()
                .map(|(level, bytes)| {
                    let region = vk::BufferImageCopy::default()
                        .buffer_offset(offset)
                        .image_subresource(vk::ImageSubresourceLayers {
                            aspect_mask: vk::ImageAspectFlags::COLOR,
                            mip_level: level as u32,
                            base_array_layer: 0,
                            layer_count: 1,
                        })
                        .image_extent(vk::Extent3D {
                            width: (extent.width >> level).max(1),
                            height: (extent.height >> level).max(1),
                            depth: 1,
                        });
                    offset += bytes.len() as u64;
                    region
                })
                .collect();
            ctx.device.cmd_copy_buffer_to_image(
                cmd,
                staging.buffer,
                image.image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &regions,
            );
            let to_read = [vk::ImageMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::COPY)
                .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
                .dst_access_mask(vk::AccessFlags2::SHADER_SAMPLED_READ)
                .old_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
                .new_layout(vk::ImageLayout::READ_ONLY_OPTIMAL)
                .image(image.image)
                .subresource_range(range)];
            ctx.device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&to_read),
            );
        });
        staging.destroy(ctx);
        result.map(|()| image)
    }

    pub fn destroy(&mut self, ctx: &Context) {
        if let Some(allocation) = self.allocation.take() {
            unsafe {
                ctx.device.destroy_image_view(self.view, None);
                ctx.device.destroy_image(self.image, None);
            }
            let _ = ctx
                .allocator
                .lock()
                .expect("allocator lock")
                .free(allocation);
        }
    }
}

pub fn image_create_info(
    format: vk::Format,
    extent: vk::Extent2D,
    layers: u32,
    usage: vk::ImageUsageFlags,
) -> vk::ImageCreateInfo<'static> {
    vk::ImageCreateInfo::default()
        .image_type(vk::ImageType::TYPE_2D)
        .format(format)
        .extent(vk::Extent3D {
            width: extent.width,
            height: extent.height,
            depth: 1,
        })
        .mip_levels(1)
        .array_layers(layers)
        .samples(vk::SampleCountFlags::TYPE_1)
        .tiling(vk::ImageTiling::OPTIMAL)
        .usage(usage)
        .sharing_mode(vk::SharingMode::EXCLUSIVE)
        .initial_layout(vk::ImageLayout::UNDEFINED)
}

pub fn is_depth_format(format: vk::Format) -> bool {
    matches!(
        format,
        vk::Format::D16_UNORM
            | vk::Format::D32_SFLOAT
            | vk::Format::X8_D24_UNORM_PACK32
            | vk::Format::D24_UNORM_S8_UINT
            | vk::Format::D32_SFLOAT_S8_UINT
    )
}

pub fn aspect_of(format: vk::Format) -> vk::ImageAspectFlags {
    if is_depth_format(format) {
        vk::ImageAspectFlags::DEPTH
    } else {
        vk::ImageAspectFlags::COLOR
    }
}

fn color_range(layers: u32) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: layers,
    }
}

/// A view of all layers and mips: `TYPE_2D` for one layer, `TYPE_2D_ARRAY` for several.
pub fn create_view(
    ctx: &Context,
    image: vk::Image,
    format: vk::Format,
    layers: u32,
    mip_levels: u32,
) -> Result<vk::ImageView> {
    let view_type = if layers > 1 {
        vk::ImageViewType::TYPE_2D_ARRAY
    } else {
        vk::ImageViewType::TYPE_2D
    };
    create_typed_view(ctx, image, format, layers, mip_levels, view_type)
}

/// A `TYPE_2D_ARRAY` view of all layers and mips, also for a single layer.
pub fn create_array_view(
    ctx: &Context,
    image: vk::Image,
    format: vk::Format,
    layers: u32,
    mip_levels: u32,
) -> Result<vk::ImageView> {
    create_typed_view(
        ctx,
        image,
        format,
        layers,
        mip_levels,
        vk::ImageViewType::TYPE_2D_ARRAY,
    )
}

fn create_typed_view(
    ctx: &Context,
    image: vk::Image,
    format: vk::Format,
    layers: u32,
    mip_levels: u32,
    view_type: vk::ImageViewType,
) -> Result<vk::ImageView> {
    let info = vk::ImageViewCreateInfo::default()
        .image(image)
        .view_type(view_type)
        .format(format)
        .subresource_range(vk::ImageSubresourceRange {
            aspect_mask: aspect_of(format),
            base_mip_level: 0,
            level_count: mip_levels,
            base_array_layer: 0,
            layer_count: layers,
        });
    Ok(unsafe { ctx.device.create_image_view(&info, None)? })
}
