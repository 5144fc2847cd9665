//! Walks a compiled render-graph plan and records it: creates the transient images (placed in
//! one allocation at the plan's alias offsets; an [`Executor`] keeps them across frames),
//! issues each pass's synchronization2 barriers,
//! begins dynamic rendering with the pass's attachments, runs the pass's callback, and wraps
//! every pass in a debug label and a pair of timestamp queries.

use std::ffi::CString;
use std::time::Instant;

use anyhow::{bail, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use probelight_graph::{
    Attachment, ClearValue, CompiledGraph, ImageBarrier, LoadOp, Plan, PlanCache, PlannedImage,
    ResourceId,
};

use super::context::Context;
use super::memory::{create_array_view, create_view, image_create_info, is_depth_format};

/// What a pass callback records with: the command buffer and the physical resources of the
/// plan, looked up by the ids the pass declared.
pub struct RecordCtx {
    pub device: ash::Device,
    pub push_descriptor: ash::khr::push_descriptor::Device,
    pub cmd: vk::CommandBuffer,
    images: Vec<Option<BoundImage>>,
    buffers: Vec<Option<vk::Buffer>>,
    /// Size of the current pass's attachments.
    pub render_extent: vk::Extent2D,
}

/// A plan image with its memory: its views and size.
#[derive(Clone, Copy, Debug)]
struct BoundImage {
    image: vk::Image,
    /// `TYPE_2D` for one layer, `TYPE_2D_ARRAY` for several.
    view: vk::ImageView,
    /// Always `TYPE_2D_ARRAY`, for shaders that sample an array of any length (shadow maps).
    array_view: vk::ImageView,
    extent: vk::Extent2D,
}

impl RecordCtx {
    fn bound(&self, id: ResourceId) -> BoundImage {
        self.images[id.0 as usize].expect("image declared by the pass")
    }
    pub fn view(&self, id: ResourceId) -> vk::ImageView {
        self.bound(id).view
    }
    pub fn array_view(&self, id: ResourceId) -> vk::ImageView {
        self.bound(id).array_view
    }
    pub fn image(&self, id: ResourceId) -> vk::Image {
        self.bound(id).image
    }
    pub fn image_extent(&self, id: ResourceId) -> vk::Extent2D {
        self.bound(id).extent
    }
    pub fn buffer(&self, id: ResourceId) -> vk::Buffer {
        self.buffers[id.0 as usize].expect("buffer declared by the pass")
    }

    /// Sets a viewport and scissor covering the current render extent.
    pub fn set_full_viewport(&self) {
        let e = self.render_extent;
        unsafe {
            self.device.cmd_set_viewport(
                self.cmd,
                0,
                &[vk::Viewport {
                    x: 0.0,
                    y: 0.0,
                    width: e.width as f32,
                    height: e.height as f32,
                    min_depth: 0.0,
                    max_depth: 1.0,
                }],
            );
            self.device
                .cmd_set_scissor(self.cmd, 0, &[vk::Rect2D::default().extent(e)]);
        }
    }
}

/// Resources the frame owns outside the graph and hands to it by id.
#[derive(Default)]
pub struct Imports {
    pub images: Vec<(ResourceId, vk::Image, vk::ImageView)>,
    pub buffers: Vec<(ResourceId, vk::Buffer)>,
}

/// How to execute a plan.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExecuteOptions {
    /// Fill every transient image with NaN (colour) or 0.5 (depth) before its first use, so a
    /// pass that reads what nobody wrote (or what an aliased predecessor left) shows it.
    pub poison_transients: bool,
}

/// GPU time of each executed pass, in execution order.
#[derive(Clone, Debug, Default)]
pub struct FrameTimings {
    pub passes: Vec<(String, f64)>,
    pub gpu_total_ms: f64,
    pub cpu_record_ms: f64,
    pub wall_ms: f64,
}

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
struct Transients {
    /// Image, default view, array view.
    images: Vec<(ResourceId, vk::Image, vk::ImageView, vk::ImageView)>,
    allocation: Option<Allocation>,
}

impl Transients {
    fn create(ctx: &Context, plan: &Plan, options: &ExecuteOptions) -> Result<Self> {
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
            if options.poison_transients {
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
            .context("cannot allocate the render graph's transient memory")?;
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
struct TransientKey {
    poisoned: bool,
    images: Vec<TransientShape>,
}

impl TransientKey {
    fn of(plan: &Plan, options: &ExecuteOptions) -> Self {
        TransientKey {
            poisoned: options.poison_transients,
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

/// Executes plans frame after frame and keeps what they can share: the recent plans
/// ([`PlanCache`]: a frame of a kept shape is not compiled again), the transient images with
/// their memory (kept while the plan's transients are the same) and the timestamp query pool.
/// [`Executor::execute`] waits for its frame; [`Executor::submit`] does not (frames in flight:
/// one executor per frame slot, reused once the slot's fence signalled).
#[derive(Default)]
pub struct Executor {
    pub plans: PlanCache,
    transients: Option<(TransientKey, Transients)>,
    query_pool: Option<(vk::QueryPool, u32)>,
    /// Frames that created their transients (the first, and every change of them).
    pub transient_builds: u64,
    /// The frame [`Executor::submit`] queued, until [`Executor::completed`] reads its times.
    pending: Option<Pending>,
}

/// A frame queued without a host wait (frames in flight): the command buffer to record it in,
/// the semaphores it waits for (with the stages that wait) and signals, and the fence that
/// signals when it completed.
pub struct Submission<'a> {
    pub cmd: vk::CommandBuffer,
    pub wait: &'a [(vk::Semaphore, vk::PipelineStageFlags2)],
    pub signal: &'a [vk::Semaphore],
    pub fence: vk::Fence,
}

/// What a queued frame's timings need once it completed.
struct Pending {
    names: Vec<String>,
    cpu_record_ms: f64,
    submitted: Instant,
}

impl Executor {
    pub fn new() -> Self {
        Self::default()
    }

    /// Records the whole plan into one command buffer, submits it and waits. Returns per-pass
    /// GPU times.
    pub fn execute(
        &mut self,
        ctx: &Context,
        graph: &mut CompiledGraph<RecordCtx>,
        imports: &Imports,
        options: &ExecuteOptions,
    ) -> Result<FrameTimings> {
        let wall = Instant::now();
        self.ensure_transients(ctx, &graph.plan, options)?;
        let query_pool = self.query_pool(ctx, (graph.plan.passes.len() as u32 * 2).max(2))?;
        let (_, transients) = self.transients.as_ref().expect("made above");
        let result = record_and_submit(ctx, graph, imports, transients, query_pool, options);
        if result.is_err() {
            // The device may still hold them (a lost device); nothing reuses them.
            self.destroy(ctx);
        }
        let mut timings = result?;
        timings.wall_ms = wall.elapsed().as_secs_f64() * 1e3;
        Ok(timings)
    }

    /// Records `graph` into `submission.cmd` and queues it as `submission` says, without
    /// waiting. Until the submission's fence signals, the frame owns this executor's transient
    /// images and query pool: the caller waits for that fence before the executor's next frame
    /// (and then reads the frame's times with [`Executor::completed`]).
    pub fn submit(
        &mut self,
        ctx: &Context,
        graph: &mut CompiledGraph<RecordCtx>,
        imports: &Imports,
        options: &ExecuteOptions,
        submission: &Submission,
    ) -> Result<()> {
        let submitted = Instant::now();
        self.ensure_transients(ctx, &graph.plan, options)?;
        let query_pool = self.query_pool(ctx, (graph.plan.passes.len() as u32 * 2).max(2))?;
        let (_, transients) = self.transients.as_ref().expect("made above");
        let (images, buffers) = bind_resources(&graph.plan, imports, transients)?;
        let cmd = submission.cmd;
        let cpu = Instant::now();
        unsafe {
            ctx.device.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )?;
            record(ctx, graph, images, buffers, query_pool, options, cmd);
            ctx.device.end_command_buffer(cmd)?;
        }
        let cpu_record_ms = cpu.elapsed().as_secs_f64() * 1e3;
        let waits: Vec<_> = submission
            .wait
            .iter()
            .map(|&(semaphore, stages)| {
                vk::SemaphoreSubmitInfo::default()
                    .semaphore(semaphore)
                    .stage_mask(stages)
            })
            .collect();
        let signals: Vec<_> = submission
            .signal
            .iter()
            .map(|&semaphore| {
                vk::SemaphoreSubmitInfo::default()
                    .semaphore(semaphore)
                    .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            })
            .collect();
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let info = vk::SubmitInfo2::default()
            .wait_semaphore_infos(&waits)
            .command_buffer_infos(&cmds)
            .signal_semaphore_infos(&signals);
        unsafe {
            // Reset only now: every error above leaves the fence signalled, so whoever waits
            // for it next does not wait for a frame that was never queued.
            ctx.device.reset_fences(&[submission.fence])?;
            ctx.device
                .queue_submit2(ctx.queue, &[info], submission.fence)
                .context("vkQueueSubmit2 failed")?;
        }
        self.pending = Some(Pending {
            names: graph.plan.passes.iter().map(|p| p.name.clone()).collect(),
            cpu_record_ms,
            submitted,
        });
        Ok(())
    }

    /// The times of the frame last [`Executor::submit`]ted, once its fence has signalled
    /// (`None` if there is none). `wall_ms` runs from the submit call to this call.
    pub fn completed(&mut self, ctx: &Context) -> Option<FrameTimings> {
        let pending = self.pending.take()?;
        let (pool, _) = self.query_pool?;
        let mut timings = read_timings(ctx, &pending.names, pool);
        timings.cpu_record_ms = pending.cpu_record_ms;
        timings.wall_ms = pending.submitted.elapsed().as_secs_f64() * 1e3;
        Some(timings)
    }

    /// Makes the kept transients those of `plan` (the GPU must be done with the old ones).
    fn ensure_transients(
        &mut self,
        ctx: &Context,
        plan: &Plan,
        options: &ExecuteOptions,
    ) -> Result<()> {
        let key = TransientKey::of(plan, options);
        if self.transients.as_ref().map(|(k, _)| k) != Some(&key) {
            if let Some((_, mut old)) = self.transients.take() {
                old.destroy(ctx);
            }
            let created = Transients::create(ctx, plan, options)?;
            self.transients = Some((key, created));
            self.transient_builds += 1;
        }
        Ok(())
    }

    /// A pool of at least `count` timestamp queries, reset.
    fn query_pool(&mut self, ctx: &Context, count: u32) -> Result<vk::QueryPool> {
        if self.query_pool.is_some_and(|(_, n)| n < count) {
            let (pool, _) = self.query_pool.take().expect("checked");
            unsafe { ctx.device.destroy_query_pool(pool, None) };
        }
        let (pool, n) = match self.query_pool {
            Some(pool) => pool,
            None => {
                let pool = unsafe {
                    ctx.device.create_query_pool(
                        &vk::QueryPoolCreateInfo::default()
                            .query_type(vk::QueryType::TIMESTAMP)
                            .query_count(count),
                        None,
                    )?
                };
                *self.query_pool.insert((pool, count))
            }
        };
        unsafe { ctx.device.reset_query_pool(pool, 0, n) };
        Ok(pool)
    }

    /// Destroys the kept images, memory and query pool (the GPU must be done with them).
    pub fn destroy(&mut self, ctx: &Context) {
        if let Some((_, mut transients)) = self.transients.take() {
            transients.destroy(ctx);
        }
        if let Some((pool, _)) = self.query_pool.take() {
            unsafe { ctx.device.destroy_query_pool(pool, None) };
        }
    }
}

/// One frame with nothing kept: [`Executor::execute`] on a new executor, then destroyed.
pub fn execute(
    ctx: &Context,
    graph: &mut CompiledGraph<RecordCtx>,
    imports: &Imports,
    options: &ExecuteOptions,
) -> Result<FrameTimings> {
    let mut executor = Executor::new();
    let result = executor.execute(ctx, graph, imports, options);
    executor.destroy(ctx);
    result
}

fn record_and_submit(
    ctx: &Context,
    graph: &mut CompiledGraph<RecordCtx>,
    imports: &Imports,
    transients: &Transients,
    query_pool: vk::QueryPool,
    options: &ExecuteOptions,
) -> Result<FrameTimings> {
    let (images, buffers) = bind_resources(&graph.plan, imports, transients)?;
    let cpu = Instant::now();
    ctx.run_commands(|cmd| record(ctx, graph, images, buffers, query_pool, options, cmd))?;
    let cpu_record_ms = cpu.elapsed().as_secs_f64() * 1e3;
    let names: Vec<String> = graph.plan.passes.iter().map(|p| p.name.clone()).collect();
    let mut timings = read_timings(ctx, &names, query_pool);
    timings.cpu_record_ms = cpu_record_ms;
    Ok(timings)
}

/// A frame's images and buffers, indexed by `ResourceId` (`None`: not live in this plan).
type BoundResources = (Vec<Option<BoundImage>>, Vec<Option<vk::Buffer>>);

/// Every image and buffer of the plan, looked up by id: the kept transients and the imports.
fn bind_resources(
    plan: &Plan,
    imports: &Imports,
    transients: &Transients,
) -> Result<BoundResources> {
    let mut images = vec![None; plan.images.len()];
    let imported = imports
        .images
        .iter()
        .map(|&(id, image, view)| (id, image, view, view));
    for (id, image, view, array_view) in transients.images.iter().copied().chain(imported) {
        let p = &plan.images[id.0 as usize];
        let extent = vk::Extent2D {
            width: p.width,
            height: p.height,
        };
        images[id.0 as usize] = Some(BoundImage {
            image,
            view,
            array_view,
            extent,
        });
    }
    let mut buffers = vec![None; plan.buffers.len()];
    for (id, buffer) in &imports.buffers {
        buffers[id.0 as usize] = Some(*buffer);
    }
    for (planned, bound) in plan.images.iter().zip(&images) {
        if planned.lifetime.is_some() && bound.is_none() {
            bail!("imported image '{}' was not provided", planned.name);
        }
    }
    Ok((images, buffers))
}

/// Records the plan into `cmd`: each pass between two timestamps and in a debug label, its
/// barriers, its dynamic rendering, its callback; then the final transitions.
fn record(
    ctx: &Context,
    graph: &mut CompiledGraph<RecordCtx>,
    images: Vec<Option<BoundImage>>,
    buffers: Vec<Option<vk::Buffer>>,
    query_pool: vk::QueryPool,
    options: &ExecuteOptions,
    cmd: vk::CommandBuffer,
) {
    let plan = graph.plan.clone();
    let mut rec = RecordCtx {
        device: ctx.device.clone(),
        push_descriptor: ctx.push_descriptor.clone(),
        cmd,
        images,
        buffers,
        render_extent: vk::Extent2D::default(),
    };
    for (index, pass) in plan.passes.iter().enumerate() {
        begin_label(ctx, cmd, &pass.name);
        unsafe {
            ctx.device.cmd_write_timestamp2(
                cmd,
                vk::PipelineStageFlags2::TOP_OF_PIPE,
                query_pool,
                index as u32 * 2,
            )
        };
        issue_barriers(ctx, &rec, &plan, &pass.image_barriers, options);
        issue_buffer_barriers(ctx, &rec, &pass.buffer_barriers);
        let rendering = !pass.color_attachments.is_empty() || pass.depth_attachment.is_some();
        if rendering {
            let (w, h) = pass
                .render_extent
                .unwrap_or((plan.output_width, plan.output_height));
            rec.render_extent = vk::Extent2D {
                width: w,
                height: h,
            };
            begin_rendering(
                ctx,
                &rec,
                &plan,
                &pass.color_attachments,
                pass.depth_attachment.as_ref(),
            );
        }
        graph.record_pass(pass.id, &mut rec);
        if rendering {
            unsafe { ctx.device.cmd_end_rendering(cmd) };
        }
        unsafe {
            ctx.device.cmd_write_timestamp2(
                cmd,
                vk::PipelineStageFlags2::ALL_COMMANDS,
                query_pool,
                index as u32 * 2 + 1,
            )
        };
        end_label(ctx, cmd);
    }
    // After the last pass: imported images to their final layouts, and imported buffers
    // made visible to the host (readback).
    issue_barriers(
        ctx,
        &rec,
        &plan,
        &plan.final_barriers,
        &ExecuteOptions::default(),
    );
    issue_buffer_barriers(ctx, &rec, &plan.final_buffer_barriers);
}

/// The GPU time of each pass (`names`, in execution order) from a completed frame's
/// timestamps; empty where they cannot be read.
fn read_timings(ctx: &Context, names: &[String], query_pool: vk::QueryPool) -> FrameTimings {
    let mut timings = FrameTimings::default();
    if names.is_empty() {
        return timings;
    }
    let mut stamps = vec![0u64; names.len() * 2];
    let read = unsafe {
        ctx.device.get_query_pool_results(
            query_pool,
            0,
            &mut stamps,
            vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
        )
    };
    if read.is_ok() {
        let period = ctx.properties.limits.timestamp_period as f64;
        for (i, name) in names.iter().enumerate() {
            let ns = stamps[2 * i + 1].saturating_sub(stamps[2 * i]) as f64 * period;
            timings.passes.push((name.clone(), ns * 1e-6));
        }
        let total = stamps[2 * names.len() - 1].saturating_sub(stamps[0]) as f64 * period;
        timings.gpu_total_ms = total * 1e-6;
    }
    timings
}

fn begin_label(ctx: &Context, cmd: vk::CommandBuffer, name: &str) {
    if let Some(debug) = &ctx.debug_utils {
        let name = CString::new(name).unwrap_or_default();
        let label = vk::DebugUtilsLabelEXT::default().label_name(&name);
        unsafe { debug.cmd_begin_debug_utils_label(cmd, &label) };
    }
}

fn end_label(ctx: &Context, cmd: vk::CommandBuffer) {
    if let Some(debug) = &ctx.debug_utils {
        unsafe { debug.cmd_end_debug_utils_label(cmd) };
    }
}

fn full_range(
    plan: &Plan,
    id: ResourceId,
    aspect: vk::ImageAspectFlags,
) -> vk::ImageSubresourceRange {
    let image = &plan.images[id.0 as usize];
    vk::ImageSubresourceRange {
        aspect_mask: aspect,
        base_mip_level: 0,
        level_count: image.mip_levels.max(1),
        base_array_layer: 0,
        layer_count: image.layers.max(1),
    }
}

fn issue_barriers(
    ctx: &Context,
    rec: &RecordCtx,
    plan: &Plan,
    barriers: &[ImageBarrier],
    options: &ExecuteOptions,
) {
    let mut vk_barriers = Vec::with_capacity(barriers.len());
    for b in barriers {
        let planned = &plan.images[b.image.0 as usize];
        let image = rec.image(b.image);
        let range = full_range(plan, b.image, b.aspect);
        let first_use = b.old_layout == vk::ImageLayout::UNDEFINED && !planned.imported;
        if options.poison_transients && first_use {
            poison(ctx, rec.cmd, image, planned.format, range, b);
            vk_barriers.push(
                vk::ImageMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::CLEAR)
                    .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                    .dst_stage_mask(b.dst_stage)
                    .dst_access_mask(b.dst_access)
                    .old_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
                    .new_layout(b.new_layout)
                    .image(image)
                    .subresource_range(range),
            );
        } else {
            vk_barriers.push(
                vk::ImageMemoryBarrier2::default()
                    .src_stage_mask(b.src_stage)
                    .src_access_mask(b.src_access)
                    .dst_stage_mask(b.dst_stage)
                    .dst_access_mask(b.dst_access)
                    .old_layout(b.old_layout)
                    .new_layout(b.new_layout)
                    .image(image)
                    .subresource_range(range),
            );
        }
    }
    if !vk_barriers.is_empty() {
        unsafe {
            ctx.device.cmd_pipeline_barrier2(
                rec.cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&vk_barriers),
            )
        };
    }
}

/// Fills an image that is about to be used for the first time with a value no pass writes.
fn poison(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    format: vk::Format,
    range: vk::ImageSubresourceRange,
    barrier: &ImageBarrier,
) {
    let to_transfer = [vk::ImageMemoryBarrier2::default()
        .src_stage_mask(barrier.src_stage)
        .src_access_mask(barrier.src_access)
        .dst_stage_mask(vk::PipelineStageFlags2::CLEAR)
        .dst_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
        .old_layout(vk::ImageLayout::UNDEFINED)
        .new_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
        .image(image)
        .subresource_range(range)];
    unsafe {
        ctx.device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().image_memory_barriers(&to_transfer),
        );
        if is_depth_format(format) {
            ctx.device.cmd_clear_depth_stencil_image(
                cmd,
                image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &vk::ClearDepthStencilValue {
                    depth: 0.5,
                    stencil: 0,
                },
                &[range],
            );
        } else {
            ctx.device.cmd_clear_color_image(
                cmd,
                image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &vk::ClearColorValue {
                    float32: [f32::NAN; 4],
                },
                &[range],
            );
        }
    }
}

fn issue_buffer_barriers(
    ctx: &Context,
    rec: &RecordCtx,
    barriers: &[probelight_graph::BufferBarrier],
) {
    let vk_barriers: Vec<_> = barriers
        .iter()
        .map(|b| {
            vk::BufferMemoryBarrier2::default()
                .src_stage_mask(b.src_stage)
                .src_access_mask(b.src_access)
                .dst_stage_mask(b.dst_stage)
                .dst_access_mask(b.dst_access)
                .buffer(rec.buffer(b.buffer))
                .offset(0)
                .size(vk::WHOLE_SIZE)
        })
        .collect();
    if !vk_barriers.is_empty() {
        unsafe {
            ctx.device.cmd_pipeline_barrier2(
                rec.cmd,
                &vk::DependencyInfo::default().buffer_memory_barriers(&vk_barriers),
            )
        };
    }
}

fn attachment_info<'a>(
    rec: &RecordCtx,
    attachment: &Attachment,
) -> vk::RenderingAttachmentInfo<'a> {
    let (load_op, clear) = match &attachment.load {
        LoadOp::Clear(ClearValue::Color(c)) => (
            vk::AttachmentLoadOp::CLEAR,
            vk::ClearValue {
                color: vk::ClearColorValue { float32: *c },
            },
        ),
        LoadOp::Clear(ClearValue::Depth(d)) => (
            vk::AttachmentLoadOp::CLEAR,
            vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: *d,
                    stencil: 0,
                },
            },
        ),
        LoadOp::Load => (vk::AttachmentLoadOp::LOAD, vk::ClearValue::default()),
        LoadOp::DontCare => (vk::AttachmentLoadOp::DONT_CARE, vk::ClearValue::default()),
    };
    vk::RenderingAttachmentInfo::default()
        .image_view(rec.view(attachment.image))
        .image_layout(attachment.layout)
        .load_op(load_op)
        // A read-only attachment keeps its contents without a write (STORE would be one).
        .store_op(match (attachment.read_only, attachment.store) {
            (true, _) => vk::AttachmentStoreOp::NONE,
            (false, true) => vk::AttachmentStoreOp::STORE,
            (false, false) => vk::AttachmentStoreOp::DONT_CARE,
        })
        .clear_value(clear)
}

fn begin_rendering(
    ctx: &Context,
    rec: &RecordCtx,
    plan: &Plan,
    colors: &[Attachment],
    depth: Option<&Attachment>,
) {
    let color_infos: Vec<_> = colors.iter().map(|a| attachment_info(rec, a)).collect();
    let depth_info = depth.map(|a| attachment_info(rec, a));
    let layers = colors
        .iter()
        .chain(depth)
        .map(|a| plan.images[a.image.0 as usize].layers)
        .max()
        .unwrap_or(1);
    let mut info = vk::RenderingInfo::default()
        .render_area(vk::Rect2D::default().extent(rec.render_extent))
        .layer_count(layers)
        .color_attachments(&color_infos);
    if let Some(d) = &depth_info {
        info = info.depth_attachment(d);
    }
    unsafe { ctx.device.cmd_begin_rendering(rec.cmd, &info) };
}
