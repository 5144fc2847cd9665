//! Walks a compiled render-graph plan and records it: creates the transient images (placed in
//! one allocation at the plan's alias offsets; an [`Executor`] keeps them across frames),
//! issues each pass's synchronization2 barriers, begins dynamic rendering with the pass's
//! attachments, runs the pass's callback, and wraps every pass in a debug label and a pair of
//! timestamp queries.
//!
//! - `record_ctx.rs`: what a pass callback records with, and the check that it only looks up
//!   what it declared;
//! - `transients.rs`: the transient images of the last few plans in one allocation, and the
//!   key two plans can share one set of them under;
//! - `commands.rs`: recording a plan into a command buffer, and reading its timestamps back.

mod commands;
mod record_ctx;
mod transients;

use std::time::Instant;

use anyhow::{Context as _, Result};
use ash::vk;
use probelight_graph::{CompiledGraph, Plan, PlanCache, ResourceId};

use super::context::Context;
use commands::{bind_resources, finished_frame_timings, record, record_and_submit};
pub use record_ctx::RecordCtx;
pub use transients::image_memory_requirements;
use transients::TransientCache;

/// Resources the frame owns outside the graph and hands to it by id.
#[derive(Default)]
pub struct Imports {
    pub images: Vec<(ResourceId, vk::Image, vk::ImageView)>,
    pub buffers: Vec<(ResourceId, vk::Buffer)>,
}

/// What [`ExecuteOptions::poison_transients`] fills a transient image with before its first
/// use: NaN in colour images, and `depth` in depth images. Frames poisoned with two depths
/// differ where a pass reads depth that no pass wrote, also where that depth is a plausible
/// value (the part of a shadow map's layer the shadow pass leaves undefined).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poison {
    pub depth: f32,
}

impl Default for Poison {
    fn default() -> Self {
        Poison { depth: 0.5 }
    }
}

/// How to execute a plan.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExecuteOptions {
    /// Fill every transient image with the poison before its first use, so a pass that reads
    /// what nobody wrote (or what an aliased predecessor left) shows it.
    pub poison_transients: Option<Poison>,
    /// Count each pass's primitives and shader invocations (pipeline-statistics queries),
    /// where the device has them (`FrameTimings::statistics`).
    pub pipeline_statistics: bool,
}

/// One pass's pipeline statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PipelineStatistics {
    pub input_assembly_primitives: u64,
    pub vertex_shader_invocations: u64,
    /// Primitives that reached clipping, and those that came out of it.
    pub clipping_invocations: u64,
    pub clipping_primitives: u64,
    pub fragment_shader_invocations: u64,
    pub compute_shader_invocations: u64,
}

impl PipelineStatistics {
    /// What the queries count, in the order the results come back (bit order).
    pub(super) const FLAGS: vk::QueryPipelineStatisticFlags =
        vk::QueryPipelineStatisticFlags::from_raw(
            vk::QueryPipelineStatisticFlags::INPUT_ASSEMBLY_PRIMITIVES.as_raw()
                | vk::QueryPipelineStatisticFlags::VERTEX_SHADER_INVOCATIONS.as_raw()
                | vk::QueryPipelineStatisticFlags::CLIPPING_INVOCATIONS.as_raw()
                | vk::QueryPipelineStatisticFlags::CLIPPING_PRIMITIVES.as_raw()
                | vk::QueryPipelineStatisticFlags::FRAGMENT_SHADER_INVOCATIONS.as_raw()
                | vk::QueryPipelineStatisticFlags::COMPUTE_SHADER_INVOCATIONS.as_raw(),
        );
    pub(super) const COUNTERS: usize = 6;

    pub(super) fn from_results(r: &[u64; Self::COUNTERS]) -> Self {
        PipelineStatistics {
            input_assembly_primitives: r[0],
            vertex_shader_invocations: r[1],
            clipping_invocations: r[2],
            clipping_primitives: r[3],
            fragment_shader_invocations: r[4],
            compute_shader_invocations: r[5],
        }
    }
}

/// The query pools a frame records into: two timestamps per pass, and with pipeline
/// statistics asked for (and available) one statistics query per pass.
#[derive(Clone, Copy)]
pub(super) struct Queries {
    pub timestamps: vk::QueryPool,
    pub statistics: Option<vk::QueryPool>,
}

/// GPU time of each executed pass, in execution order, and where the frame's work fell on
/// the CPU's clock.
#[derive(Clone, Debug, Default)]
pub struct FrameTimings {
    pub passes: Vec<(String, f64)>,
    /// When each pass began, ms after the frame's first timestamp (the order of `passes`).
    pub pass_start_ms: Vec<f64>,
    pub gpu_total_ms: f64,
    pub cpu_record_ms: f64,
    pub wall_ms: f64,
    /// What the CPU did for the frame, in order (filled by the executor and its callers).
    pub cpu_scopes: Vec<CpuScope>,
    /// Where the frame's first timestamp fell on the CPU's clock.
    pub gpu_clock: Option<GpuClock>,
    /// Each pass's pipeline statistics (the order of `passes`); empty unless asked for and
    /// the device has them.
    pub statistics: Vec<PipelineStatistics>,
}

/// One stretch of CPU work: declaring, compiling, recording, submitting and waiting...
#[derive(Clone, Debug)]
pub struct CpuScope {
    pub name: &'static str,
    pub start: Instant,
    pub end: Instant,
}

/// The CPU instant of the frame's first GPU timestamp, and how it was found.
#[derive(Clone, Debug)]
pub struct GpuClock {
    pub first_timestamp: Instant,
    /// `Some(max deviation in ns)`: read through `VK_EXT_calibrated_timestamps` right after
    /// the frame; `None`: without it, the frame's last timestamp is taken to be when the
    /// wait for its fence returned (an upper bound: the GPU track is drawn late by the wake-up
    /// latency).
    pub calibration_deviation_ns: Option<u64>,
}

/// Executes plans frame after frame and keeps what they can share: the recent plans
/// ([`PlanCache`]: a frame of a kept shape is not compiled again), the transient images with
/// their memory (the sets of the last few plan shapes, all in one allocation:
/// `transients.rs`) and the timestamp query pool.
/// [`Executor::execute`] waits for its frame; [`Executor::submit`] does not (frames in flight:
/// one executor per frame slot, reused once the slot's fence signalled).
#[derive(Default)]
pub struct Executor {
    pub plans: PlanCache,
    transients: TransientCache,
    query_pool: Option<(vk::QueryPool, u32)>,
    statistics_pool: Option<(vk::QueryPool, u32)>,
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
    /// When recording began and ended, and when the submission was queued.
    recording: (Instant, Instant),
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
        let queries = self.queries(ctx, &graph.plan, options)?;
        let transients = self.transients.images_for(ctx, &graph.plan, options)?;
        let result = record_and_submit(ctx, graph, imports, transients, queries, options);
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
        let queries = self.queries(ctx, &graph.plan, options)?;
        let transients = self.transients.images_for(ctx, &graph.plan, options)?;
        let (images, buffers) = bind_resources(&graph.plan, imports, transients)?;
        let cmd = submission.cmd;
        let cpu = Instant::now();
        unsafe {
            ctx.device.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )?;
            record(ctx, graph, images, buffers, queries, options, cmd);
            ctx.device.end_command_buffer(cmd)?;
        }
        let recorded = Instant::now();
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
            recording: (cpu, recorded),
            submitted: Instant::now(),
        });
        Ok(())
    }

    /// The times of the frame last [`Executor::submit`]ted, once its fence has signalled
    /// (`None` if there is none). `wall_ms` runs from the start of its recording to this call.
    pub fn completed(&mut self, ctx: &Context) -> Option<FrameTimings> {
        let pending = self.pending.take()?;
        let (pool, _) = self.query_pool?;
        let queries = Queries {
            timestamps: pool,
            statistics: None,
        };
        // The frame finished before this call (its fence had signalled): without a calibrated
        // clock, this call is an upper bound of when.
        let now = Instant::now();
        let mut timings = finished_frame_timings(
            ctx,
            &pending.names,
            queries,
            pending.recording,
            ("submit", pending.submitted),
            now,
        );
        timings.wall_ms = (now - pending.recording.0).as_secs_f64() * 1e3;
        Some(timings)
    }

    /// Sets of transient images created (the first frame's, and each new shape's that no kept
    /// set fits).
    pub fn transient_sets_created(&self) -> u64 {
        self.transients.sets_created
    }

    /// Allocations the transient images were bound into (the first, and each set that did not
    /// fit the kept one).
    pub fn transient_allocations(&self) -> u64 {
        self.transients.allocations
    }

    /// The frame's query pools for `plan`, reset.
    fn queries(&mut self, ctx: &Context, plan: &Plan, options: &ExecuteOptions) -> Result<Queries> {
        let passes = plan.passes.len() as u32;
        let timestamps = query_pool(
            ctx,
            &mut self.query_pool,
            vk::QueryType::TIMESTAMP,
            vk::QueryPipelineStatisticFlags::empty(),
            (passes * 2).max(2),
        )?;
        let statistics = if options.pipeline_statistics && ctx.pipeline_statistics {
            Some(query_pool(
                ctx,
                &mut self.statistics_pool,
                vk::QueryType::PIPELINE_STATISTICS,
                PipelineStatistics::FLAGS,
                passes.max(1),
            )?)
        } else {
            None
        };
        Ok(Queries {
            timestamps,
            statistics,
        })
    }

    /// Destroys the kept images, memory and query pool (the GPU must be done with them).
    pub fn destroy(&mut self, ctx: &Context) {
        self.transients.free(ctx);
        for (pool, _) in [self.query_pool.take(), self.statistics_pool.take()]
            .into_iter()
            .flatten()
        {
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

/// The pool kept in `slot`, grown to at least `count` queries of `kind`, reset.
fn query_pool(
    ctx: &Context,
    slot: &mut Option<(vk::QueryPool, u32)>,
    kind: vk::QueryType,
    statistics: vk::QueryPipelineStatisticFlags,
    count: u32,
) -> Result<vk::QueryPool> {
    if slot.is_some_and(|(_, n)| n < count) {
        let (pool, _) = slot.take().expect("checked");
        unsafe { ctx.device.destroy_query_pool(pool, None) };
    }
    let (pool, n) = match *slot {
        Some(pool) => pool,
        None => {
            let pool = unsafe {
                ctx.device.create_query_pool(
                    &vk::QueryPoolCreateInfo::default()
                        .query_type(kind)
                        .pipeline_statistics(statistics)
                        .query_count(count),
                    None,
                )?
            };
            *slot.insert((pool, count))
        }
    };
    unsafe { ctx.device.reset_query_pool(pool, 0, n) };
    Ok(pool)
}
