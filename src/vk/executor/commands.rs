//! Recording a plan into a command buffer (barriers, dynamic rendering, the passes' callbacks,
//! labels and timestamps), and reading the timestamps back.

use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use ash::vk;
use probelight_graph::{
    Attachment, ClearValue, CompiledGraph, ImageBarrier, LoadOp, Plan, ResourceId,
};

use super::record_ctx::{BoundImage, Declared, RecordCtx};
use super::transients::Transients;
use super::{
    CpuScope, ExecuteOptions, FrameTimings, GpuClock, Imports, PipelineStatistics, Poison, Queries,
};
use crate::vk::context::Context;
use crate::vk::memory::is_depth_format;

pub(super) fn record_and_submit(
    ctx: &Context,
    graph: &mut CompiledGraph<RecordCtx>,
    imports: &Imports,
    transients: &Transients,
    queries: Queries,
    options: &ExecuteOptions,
) -> Result<FrameTimings> {
    let (images, buffers) = bind_resources(&graph.plan, imports, transients)?;
    let cpu = Instant::now();
    let recorded = ctx.run_commands(|cmd| {
        record(ctx, graph, images, buffers, queries, options, cmd);
        Instant::now()
    })?;
    let done = Instant::now();
    let names: Vec<String> = graph.plan.passes.iter().map(|p| p.name.clone()).collect();
    Ok(finished_frame_timings(
        ctx,
        &names,
        queries,
        (cpu, recorded),
        ("submit and wait", done),
        done,
    ))
}

/// The times of a frame the device has finished: its passes' timestamps (and statistics, where
/// counted), its recording (`recording`: start and end) and what followed it up to `after`'s
/// instant on the CPU track, and where its GPU work fell on the CPU clock, read through
/// calibrated timestamps now or else taken to have ended at `finished`.
pub(super) fn finished_frame_timings(
    ctx: &Context,
    names: &[String],
    queries: Queries,
    recording: (Instant, Instant),
    after: (&'static str, Instant),
    finished: Instant,
) -> FrameTimings {
    let clock = ctx.device_clock_now().map(|now| (now, Instant::now()));
    let (mut timings, first_stamp) =
        read_timings(ctx, names, queries.timestamps, queries.statistics);
    let (start, end) = recording;
    timings.cpu_record_ms = (end - start).as_secs_f64() * 1e3;
    timings.cpu_scopes.push(CpuScope {
        name: "record",
        start,
        end,
    });
    timings.cpu_scopes.push(CpuScope {
        name: after.0,
        start: end,
        end: after.1,
    });
    timings.gpu_clock =
        first_stamp.and_then(|first| gpu_clock(ctx, &timings, first, clock, finished));
    timings
}

/// Where a frame's first timestamp `first` fell on the CPU clock: from a calibrated reading of
/// the device clock (`clock`: ticks and deviation, and when it was read), or else taking the
/// frame's last timestamp to be at `finished` (an upper bound).
fn gpu_clock(
    ctx: &Context,
    timings: &FrameTimings,
    first: u64,
    clock: Option<((u64, u64), Instant)>,
    finished: Instant,
) -> Option<GpuClock> {
    let period_ns = f64::from(ctx.properties.limits.timestamp_period);
    match clock {
        Some(((now, deviation), at)) => {
            let ago = Duration::from_nanos((now.saturating_sub(first) as f64 * period_ns) as u64);
            Some(GpuClock {
                first_timestamp: at.checked_sub(ago)?,
                calibration_deviation_ns: Some(deviation),
            })
        }
        None => Some(GpuClock {
            first_timestamp: finished
                .checked_sub(Duration::from_secs_f64(timings.gpu_total_ms * 1e-3))?,
            calibration_deviation_ns: None,
        }),
    }
}

/// A frame's images and buffers, indexed by `ResourceId` (`None`: not live in this plan).
type BoundResources = (Vec<Option<BoundImage>>, Vec<Option<vk::Buffer>>);

/// Every image and buffer of the plan, looked up by id: the kept transients and the imports.
pub(super) fn bind_resources(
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
/// barriers, its dynamic rendering and callback (inside a pipeline-statistics query where
/// asked for); then the final transitions.
pub(super) fn record(
    ctx: &Context,
    graph: &mut CompiledGraph<RecordCtx>,
    images: Vec<Option<BoundImage>>,
    buffers: Vec<Option<vk::Buffer>>,
    queries: Queries,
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
        declared: None,
    };
    for (index, pass) in plan.passes.iter().enumerate() {
        ctx.begin_label(cmd, &pass.name);
        unsafe {
            ctx.device.cmd_write_timestamp2(
                cmd,
                vk::PipelineStageFlags2::TOP_OF_PIPE,
                queries.timestamps,
                index as u32 * 2,
            )
        };
        issue_barriers(ctx, &rec, &plan, &pass.image_barriers, options);
        issue_buffer_barriers(ctx, &rec, &pass.buffer_barriers);
        if let Some(pool) = queries.statistics {
            let flags = vk::QueryControlFlags::empty();
            unsafe { ctx.device.cmd_begin_query(cmd, pool, index as u32, flags) };
        }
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
        if cfg!(debug_assertions) {
            rec.declared = Some(Declared::of(&plan, pass));
        }
        graph.record_pass(pass.id, &mut rec);
        rec.declared = None;
        if rendering {
            unsafe { ctx.device.cmd_end_rendering(cmd) };
        }
        if let Some(pool) = queries.statistics {
            unsafe { ctx.device.cmd_end_query(cmd, pool, index as u32) };
        }
        unsafe {
            ctx.device.cmd_write_timestamp2(
                cmd,
                vk::PipelineStageFlags2::ALL_COMMANDS,
                queries.timestamps,
                index as u32 * 2 + 1,
            )
        };
        ctx.end_label(cmd);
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
/// timestamps, and the first timestamp; with `statistics`, each pass's pipeline statistics;
/// empty where they cannot be read.
fn read_timings(
    ctx: &Context,
    names: &[String],
    query_pool: vk::QueryPool,
    statistics: Option<vk::QueryPool>,
) -> (FrameTimings, Option<u64>) {
    let mut timings = FrameTimings::default();
    if names.is_empty() {
        return (timings, None);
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
    if let Some(pool) = statistics {
        // One element per query: ash counts the queries by the slice's length.
        let mut counts = vec![[0u64; PipelineStatistics::COUNTERS]; names.len()];
        let read = unsafe {
            ctx.device.get_query_pool_results(
                pool,
                0,
                &mut counts,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        };
        if read.is_ok() {
            timings.statistics = counts
                .iter()
                .map(PipelineStatistics::from_results)
                .collect();
        }
    }
    if read.is_ok() {
        let period = ctx.properties.limits.timestamp_period as f64;
        let ms = |from: u64, to: u64| to.saturating_sub(from) as f64 * period * 1e-6;
        for (i, name) in names.iter().enumerate() {
            timings
                .passes
                .push((name.clone(), ms(stamps[2 * i], stamps[2 * i + 1])));
            timings.pass_start_ms.push(ms(stamps[0], stamps[2 * i]));
        }
        timings.gpu_total_ms = ms(stamps[0], stamps[2 * names.len() - 1]);
        return (timings, Some(stamps[0]));
    }
    (timings, None)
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
        if let (Some(poisoned), true) = (options.poison_transients, first_use) {
            poison(ctx, rec.cmd, image, (planned.format, poisoned), range, b);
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
    (format, poisoned): (vk::Format, Poison),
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
                    depth: poisoned.depth,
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
