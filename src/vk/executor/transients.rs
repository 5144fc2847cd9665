//! The transient images of the recent plans, bound into one shared allocation at each plan's
//! alias offsets, and the key under which two plans can share one set of them.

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

/// How many plans' transient images an executor keeps: a window's frames go through a few
/// shapes (a moving camera, the first still frames with the coverage pass and the later ones
/// without, an exposure change that runs tone mapping alone), and each switch between two
/// kept shapes costs no allocation and no first touch of fresh memory.
pub(super) const KEPT_TRANSIENT_SETS: usize = 4;

/// The transient images of the recent plans, every set bound into one allocation: only one
/// frame at a time runs on an executor (the GPU is done with the last one before the next is
/// recorded), and each frame's first use of a transient image leaves its contents undefined,
/// so the sets of different plans may overlap in memory as the images of one plan already do.
/// The allocation is as large as the largest set it held since it was last made.
#[derive(Default)]
pub(super) struct TransientCache {
    /// Most recently used first.
    sets: Vec<(TransientKey, Transients)>,
    memory: Option<TransientMemory>,
    /// Sets of images created, and allocations made, since the executor was made.
    pub(super) sets_created: u64,
    pub(super) allocations: u64,
}

/// The allocation the kept sets are bound into, and the memory types it may have been given.
struct TransientMemory {
    allocation: Allocation,
    type_bits: u32,
}

/// The transient images of one plan (each with its default and its array view), bound into
/// a [`TransientCache`]'s allocation at the plan's alias offsets.
pub(super) struct Transients {
    pub(super) images: Vec<(ResourceId, vk::Image, vk::ImageView, vk::ImageView)>,
}

/// What the images of one plan need of the memory they are bound into.
struct MemoryNeeds {
    size: u64,
    alignment: u64,
    type_bits: u32,
}

impl TransientCache {
    /// The transient images of `plan`, from a kept set or made now (the GPU must be done with
    /// every kept set).
    pub(super) fn images_for(
        &mut self,
        ctx: &Context,
        plan: &Plan,
        options: &ExecuteOptions,
    ) -> Result<&Transients> {
        let key = TransientKey::of(plan, options);
        if let Some(i) = self.sets.iter().position(|(k, _)| *k == key) {
            self.sets[..=i].rotate_right(1);
        } else {
            let mut set = Transients { images: Vec::new() };
            if let Err(e) = self.make(ctx, plan, options, &mut set) {
                set.destroy(ctx);
                return Err(e);
            }
            self.sets_created += 1;
            self.sets.insert(0, (key, set));
            for (_, mut evicted) in self.sets.drain(KEPT_TRANSIENT_SETS.min(self.sets.len())..) {
                evicted.destroy(ctx);
            }
        }
        Ok(&self.sets[0].1)
    }

    /// Creates `plan`'s images into `set` and binds them, into the kept allocation where they
    /// fit it and otherwise into a new one (the kept sets are then destroyed with the old).
    fn make(
        &mut self,
        ctx: &Context,
        plan: &Plan,
        options: &ExecuteOptions,
        set: &mut Transients,
    ) -> Result<()> {
        let (needs, offsets) = set.create_images(ctx, plan, options)?;
        if offsets.is_empty() {
            return Ok(());
        }
        let fits = self.memory.as_ref().is_some_and(|m| {
            m.allocation.size() >= needs.size
                && m.allocation.offset() % needs.alignment == 0
                && m.type_bits & needs.type_bits == m.type_bits
        });
        if !fits {
            self.free(ctx);
            let allocation = ctx
                .allocator
                .lock()
                .expect("allocator lock")
                .allocate(&AllocationCreateDesc {
                    name: "render-graph transients",
                    requirements: vk::MemoryRequirements {
                        size: needs.size,
                        alignment: needs.alignment,
                        memory_type_bits: needs.type_bits,
                    },
                    location: MemoryLocation::GpuOnly,
                    linear: false,
                    allocation_scheme: AllocationScheme::GpuAllocatorManaged,
                })
                .map_err(|e| out_of_memory(plan, needs.size, e))?;
            self.allocations += 1;
            self.memory = Some(TransientMemory {
                allocation,
                type_bits: needs.type_bits,
            });
        }
        let allocation = &self.memory.as_ref().expect("made above").allocation;
        set.bind(ctx, plan, allocation, &offsets)
    }

    /// Destroys every kept set and frees the allocation (the GPU must be done with them).
    pub(super) fn free(&mut self, ctx: &Context) {
        for (_, mut set) in self.sets.drain(..) {
            set.destroy(ctx);
        }
        if let Some(memory) = self.memory.take() {
            let _ = ctx
                .allocator
                .lock()
                .expect("allocator lock")
                .free(memory.allocation);
        }
    }
}

impl Transients {
    /// Creates the plan's transient images, not yet bound: what memory they need, and each
    /// one's offset in it.
    fn create_images(
        &mut self,
        ctx: &Context,
        plan: &Plan,
        options: &ExecuteOptions,
    ) -> Result<(MemoryNeeds, Vec<u64>)> {
        let mut needs = MemoryNeeds {
            size: 0,
            alignment: 1,
            type_bits: u32::MAX,
        };
        let mut offsets = Vec::new();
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
            self.images.push((
                image.id,
                handle,
                vk::ImageView::null(),
                vk::ImageView::null(),
            ));
            let req = unsafe { ctx.device.get_image_memory_requirements(handle) };
            if req.size > slot.size {
                bail!(
                    "image '{}' needs {} bytes, its slot has {}",
                    image.name,
                    req.size,
                    slot.size
                );
            }
            needs.type_bits &= req.memory_type_bits;
            needs.alignment = needs.alignment.max(req.alignment);
            needs.size = needs.size.max(slot.offset + slot.size);
            offsets.push(slot.offset);
        }
        Ok((needs, offsets))
    }

    /// Binds the images at `offsets` of `allocation` and makes their views.
    fn bind(
        &mut self,
        ctx: &Context,
        plan: &Plan,
        allocation: &Allocation,
        offsets: &[u64],
    ) -> Result<()> {
        for (entry, &offset) in self.images.iter_mut().zip(offsets) {
            let (id, handle, ..) = *entry;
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
            entry.2 = view;
            entry.3 = create_array_view(ctx, handle, image.format, image.layers, image.mip_levels)?;
        }
        Ok(())
    }

    fn destroy(&mut self, ctx: &Context) {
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
