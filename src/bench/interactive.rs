//! `probelight bench --interactive`: what a window's frame costs when only part of the scene
//! changed, headless, through the same caches as `probelight view` (`frame::FrameCaches`):
//!
//! - **full**: nothing kept (the shadow maps invalidated, a new running mean), the camera moved;
//! - **camera**: the camera moved, the shadow maps kept;
//! - **exposure**: nothing moved, the exposure changed: only tone mapping of the kept,
//!   post-processed HDR image runs.
//!
//! Each kind is timed `--frames` times (default 5), interleaved, and reported as medians with
//! its ratio to the full frame. Every frame's passes are checked against what its kind must
//! and must not run, so the numbers cannot silently measure something else.

use anyhow::{bail, Result};

use super::{emit_csv, BenchArgs};
use crate::frame::{self, ensure_running_mean, ensure_shadow_cache, FrameCaches, Output};
use crate::job::Job;
use crate::passes::accumulate::RunningMean;
use crate::passes::shadow::ShadowCache;
use crate::renderer::{Renderer, SceneGpu};
use crate::view::Orbit;
use crate::vk::{Executor, FrameTimings};

/// Degrees the camera turns between two frames that move it.
const ORBIT_STEP_DEG: f32 = 5.0;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Change {
    Full,
    Camera,
    Exposure,
}

impl Change {
    const ALL: [Change; 3] = [Change::Full, Change::Camera, Change::Exposure];

    fn name(self) -> &'static str {
        match self {
            Change::Full => "full",
            Change::Camera => "camera",
            Change::Exposure => "exposure",
        }
    }

    /// Whether a frame of this kind runs `prefix`'s passes; `None`: either is right.
    fn runs(self, prefix: &str) -> Option<bool> {
        match (self, prefix) {
            (Change::Full, "shadow_maps" | "gbuffer" | "tonemap") => Some(true),
            (Change::Camera, "shadow_maps") => Some(false),
            (Change::Camera, "gbuffer" | "tonemap") => Some(true),
            (
                Change::Exposure,
                "shadow_maps" | "gbuffer" | "light_batch" | "coverage" | "glow" | "vignette",
            ) => Some(false),
            (Change::Exposure, "tonemap") => Some(true),
            _ => None,
        }
    }
}

pub(super) fn run(args: &BenchArgs, renderer: &Renderer) -> Result<()> {
    let mut job = Job::prepare(args.scene.as_deref(), &args.overrides)?;
    let settings = job.settings(Output::Ldr)?;
    let ctx = &renderer.ctx;
    let mut scene = job.upload(renderer, &settings)?;
    let mut shadows = None;
    let mut mean = None;
    let mut executor = Executor::new();
    let result = measure(
        args,
        renderer,
        &mut job,
        settings,
        &mut scene,
        (&mut shadows, &mut mean, &mut executor),
    );
    executor.destroy(ctx);
    scene.destroy(ctx);
    if let Some(mut cache) = shadows {
        cache.destroy(ctx);
    }
    if let Some(mut mean) = mean {
        mean.destroy(ctx);
    }
    let rows = result?;
    emit_csv(&rows, args.csv.as_deref())
}

/// What the frames keep: the shadow maps, the HDR image, the executor's plan and transients.
type Kept<'a> = (
    &'a mut Option<ShadowCache>,
    &'a mut Option<RunningMean>,
    &'a mut Executor,
);

fn measure(
    args: &BenchArgs,
    renderer: &Renderer,
    job: &mut Job,
    mut settings: frame::FrameSettings,
    scene: &mut SceneGpu,
    (shadows, mean, executor): Kept,
) -> Result<Vec<String>> {
    let ctx = &renderer.ctx;
    let (w, h) = (settings.width, settings.height);
    ensure_running_mean(ctx, mean, 1, (w, h), renderer.hdr_format)?;
    ensure_shadow_cache(ctx, shadows, &settings, scene.shadow_map_count)?;
    if shadows.is_none() {
        bail!("the scene's shadow maps do not fit one kept image (too many or too large): nothing to keep across frames");
    }
    let mut orbit = Orbit::from_camera(&job.scene.camera);
    let frames = args.frames.unwrap_or(5).max(1);
    let mut times: Vec<Vec<FrameTimings>> = vec![Vec::new(); Change::ALL.len()];
    let bar = crate::progress::bar((frames * Change::ALL.len()) as u64, "frames");
    // One untimed full frame first: pipelines, caches and memory warm.
    for change in std::iter::once(Change::Full).chain((0..frames).flat_map(|_| Change::ALL)) {
        let kept_mean = mean.as_mut().expect("made above");
        match change {
            Change::Full | Change::Camera => {
                if change == Change::Full {
                    shadows.as_mut().expect("made above").maps.invalidate();
                }
                orbit.yaw += ORBIT_STEP_DEG.to_radians();
                job.scene.camera.position = orbit.position();
                scene.set_camera(job.view_projection(&settings), job.scene.camera.position);
                kept_mean.restart();
            }
            Change::Exposure => settings.exposure *= std::f32::consts::SQRT_2,
        }
        let mut caches = FrameCaches {
            shadows: shadows.as_mut(),
            mean: mean.as_mut(),
            executor: Some(&mut *executor),
        };
        let rendered = frame::render_cached(renderer, scene, &settings, &mut caches)?;
        check_passes(change, &rendered.timings)?;
        times[Change::ALL
            .iter()
            .position(|&c| c == change)
            .expect("listed")]
        .push(rendered.timings);
        bar.inc(1);
    }
    bar.finish_and_clear();
    eprintln!(
        "bench --interactive: {} plans compiled, {} reused; {} sets of transient images created, in {} allocations",
        executor.plans.misses(),
        executor.plans.hits(),
        executor.transient_sets_created(),
        executor.transient_allocations()
    );
    // The warm-up frame is the first of "full".
    times[0].remove(0);
    let median = |mut values: Vec<f64>| super::median(&mut values);
    let full_gpu = median(times[0].iter().map(|t| t.gpu_total_ms).collect());
    let full_wall = median(times[0].iter().map(|t| t.wall_ms).collect());
    let mut rows = vec!["change,gpu_ms,wall_ms,gpu_ratio,wall_ratio,frames_per_second".to_owned()];
    for (change, kind) in Change::ALL.iter().zip(&times) {
        let gpu = median(kind.iter().map(|t| t.gpu_total_ms).collect());
        let wall = median(kind.iter().map(|t| t.wall_ms).collect());
        rows.push(format!(
            "{},{gpu:.2},{wall:.2},{:.3},{:.3},{:.1}",
            change.name(),
            gpu / full_gpu,
            wall / full_wall,
            1e3 / wall
        ));
    }
    Ok(rows)
}

/// Fails where a frame ran a pass its kind must not run, or missed one it must.
fn check_passes(change: Change, timings: &FrameTimings) -> Result<()> {
    for prefix in [
        "shadow_maps",
        "gbuffer",
        "light_batch",
        "coverage",
        "glow",
        "vignette",
        "tonemap",
    ] {
        let ran = timings
            .passes
            .iter()
            .any(|(name, _)| name.starts_with(prefix));
        if let Some(expected) = change.runs(prefix) {
            if ran != expected {
                bail!(
                    "a '{}' frame {} '{prefix}' passes: the caches did not do what this benchmark measures",
                    change.name(),
                    if ran { "ran" } else { "did not run" }
                );
            }
        }
    }
    Ok(())
}
