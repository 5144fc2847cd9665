//! The transient images of one plan, bound into one shared allocation at the plan's alias
//! offsets, and the key under which two plans can share them.

use anyhow::{bail, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use probelight_graph::{Plan, PlannedImage, ResourceId};

use super::ExecuteOptions;
use crate::vk::context::Context;
use crate::vk::memory::{create_array_view, create_view, image_create_info};

/// Query callback for `CompileOptions::image_memory`: the real size and alignment of an image,
/// asked of the device without creating it (Vulkan 1.3 maintenance4).
pub fn image_memory_requirements(ctx: &Context, image: &PlannedImage) -> vk::MemoryRequirements {
    let info = image_create_info(
        image.format,
        vk::Extent2D {
            width: image.width,
            height: image.height,
        },
        image.layers,
        image.usage,
    );
    let query = vk::DeviceImageMemoryRequirements::default().create_info(&info);
    let mut out = vk::MemoryRequirements2::default();
    unsafe {
        ctx.device
            .get_device_image_memory_requirements(&query, &mut out)
    };
    out.memory_requirements
}

/// The transient images of one plan, bound into one shared allocation.
pub(super) struct Transients {
    /// Image, default view, array view.
    pub(super) images: Vec<(ResourceId, vk::Image, vk::ImageView, vk::ImageView)>,
    pub(super) allocation: Option<Allocation>,
}

impl Transients {
    pub(super) fn create(ctx: &Context, plan: &Plan, options: &ExecuteOptions) -> Result<Self> {
        let mut transients = Transients {
            images: Vec::new(),
            allocation: None,
        };
        if let Err(e) = transients.create_inner(ctx, plan, options) {
            transients.destroy(ctx);
            return Err(e);
        }
        Ok(transients)
    }

    fn create_inner(&mut self, ctx: &Context, plan: &Plan, options: &ExecuteOptions) -> Result<()> {
        let mut type_bits = u32::MAX;
        let mut alignment = 1;
        let mut placed = Vec::new();
        for image in plan
            .images
            .iter()
            .filter(|i| !i.imported && i.lifetime.is_some())
        {
            let slot = image
                .alias
                .as_ref()
                .with_context(|| format!("plan has no memory slot for '{}'", image.name))?;
            let mut usage = image.usage;
            if options.poison_transients.is_some() {
                usage |= vk::ImageUsageFlags::TRANSFER_DST;
            }
            let extent = vk::Extent2D {
                width: image.width,
                height: image.height,
            };
            let info = image_create_info(image.format, extent, image.layers, usage);
            let handle = unsafe { ctx.device.create_image(&info, None)? };
            ctx.set_name(handle, &image.name);
            let req = unsafe { ctx.device.get_image_memory_requirements(handle) };
            if req.size > slot.size {
                unsafe { ctx.device.destroy_image(handle, None) };
                bail!(
                    "image '{}' needs {} bytes, its slot has {}",
                    image.name,
                    req.size,
                    slot.size
                );
            }
            type_bits &= req.memory_type_bits;
            alignment = alignment.max(req.alignment);
            placed.push((image.id, handle, slot.offset));
            self.images.push((
                image.id,
                handle,
                vk::ImageView::null(),
                vk::ImageView::null(),
            ));
        }
        if placed.is_empty() {
            return Ok(());
        }
        let heap_size = plan
            .images
            .iter()
            .filter_map(|i| i.alias.as_ref().map(|s| s.offset + s.size))
            .max()
            .unwrap_or(0);
        let allocation = ctx
            .allocator
            .lock()
            .expect("allocator lock")
            .allocate(&AllocationCreateDesc {
                name: "render-graph transients",
                requirements: vk::MemoryRequirements {
                    size: heap_size,
                    alignment,
                    memory_type_bits: type_bits,
                },
                location: MemoryLocation::GpuOnly,
                linear: false,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|e| out_of_memory(plan, heap_size, e))?;
        for (i, (id, handle, offset)) in placed.into_iter().enumerate() {
            unsafe {
                ctx.device.bind_image_memory(
                    handle,
                    allocation.memory(),
                    allocation.offset() + offset,
                )?
            };
            let image = &plan.images[id.0 as usize];
            let view = create_view(ctx, handle, image.format, image.layers, image.mip_levels)?;
            ctx.set_name(view, &image.name);
            self.images[i].2 = view;
            let array_view =
                create_array_view(ctx, handle, image.format, image.layers, image.mip_levels)?;
            self.images[i].3 = array_view;
        }
        self.allocation = Some(allocation);
        Ok(())
    }

    pub(super) fn destroy(&mut self, ctx: &Context) {
        unsafe {
            for (_, image, view, array_view) in self.images.drain(..) {
                for v in [view, array_view] {
                    if v != vk::ImageView::null() {
                        ctx.device.destroy_image_view(v, None);
                    }
                }
                ctx.device.destroy_image(image, None);
            }
        }
        if let Some(a) = self.allocation.take() {
            let _ = ctx.allocator.lock().expect("allocator lock").free(a);
        }
    }
}

/// One transient image as [`TransientKey`] compares it: id, format, size, layers, mip
/// levels, usage, and its memory slot (offset, size).
type TransientShape = (
    ResourceId,
    vk::Format,
    (u32, u32),
    u32,
    u32,
    vk::ImageUsageFlags,
    (u64, u64),
);

/// The transient images a plan needs, as plain data: two plans with the same key can share
/// one set of images and memory.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct TransientKey {
    poisoned: bool,
    images: Vec<TransientShape>,
}

impl TransientKey {
    pub(super) fn of(plan: &Plan, options: &ExecuteOptions) -> Self {
        TransientKey {
            poisoned: options.poison_transients.is_some(),
            images: plan
                .images
                .iter()
                .filter(|i| !i.imported && i.lifetime.is_some())
                .map(|i| {
                    let slot = i.alias.as_ref().map_or((0, 0), |s| (s.offset, s.size));
                    (
                        i.id,
                        i.format,
                        (i.width, i.height),
                        i.layers,
                        i.mip_levels,
                        i.usage,
                        slot,
                    )
                })
                .collect(),
        }
    }
}

/// The one-line error of a frame whose transient images do not fit: how much, the largest
/// image, and the settings that size them.
fn out_of_memory(plan: &Plan, bytes: u64, error: gpu_allocator::AllocationError) -> anyhow::Error {
    let mib = |b: u64| b as f64 / (1 << 20) as f64;
    let largest = plan
        .images
        .iter()
        .filter(|i| !i.imported && i.lifetime.is_some())
        .filter_map(|i| Some((i, i.alias.as_ref()?.size)))
        .max_by_key(|(_, size)| *size);
    let largest = largest.map_or(String::new(), |(image, size)| {
        let layers = if image.layers > 1 {
            format!(" x {} layers", image.layers)
        } else {
            String::new()
        };
        format!(
            " (the largest: '{}', {}x{}{layers}, {:.0} MiB)",
            image.name,
            image.width,
            image.height,
            mib(size)
        )
    });
    anyhow::anyhow!(
        "cannot allocate the frame's {:.0} MiB of transient images{largest}: {error}; \
         lower --ssaa, --width/--height, --shadow-res or --shadow-maps",
        mib(bytes)
    )
}
