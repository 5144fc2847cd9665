//! `probelight bench`: timed renders.
//!
//! - Without `--accuracy` (`bench/performance.rs`): frame time of one scene (default: the built-in
//!   one) while one parameter moves: the number of lights, the resolution, the triangle count
//!   (models), each for both G-buffer layouts.
//! - With `--accuracy` (`bench/accuracy.rs`): run time against error on the Mitsuba references of
//!   `tests/reference/`, sweeping the number of lights for each light method, and for median
//!   cut the batch size, shadow resolution and SSAA.
//! - With `--interactive` (`bench/interactive.rs`): what a window's frame costs when only the camera or
//!   only the exposure changed, against a frame that keeps nothing.
//! - With `--soak` (`bench/soak.rs`): memory over many frames in one process.
//! - With `--limits` (`bench/limits.rs`): environment maps at the device's largest image size.
//! - With `--paper` (`bench/paper.rs`): the paper's results table (64 lights; its models' triangle
//!   counts, resolutions and SSAA), each row in the paper's configuration and in the default one.
//!
//! All print CSV, and write it (`--csv`), a PNG (`--plot`) and, for `--accuracy`, a Markdown
//! summary (`--summary`). Times are medians over `--frames` frames of `FrameTimings`:
//! `gpu_total_ms` (GPU timestamps; on lavapipe each timestamp flushes, so the passes run one
//! after another) and `wall_ms` (submit to fence).

mod accuracy;
mod calibrate;
mod interactive;
mod limits;
mod paper;
mod performance;
pub(crate) mod plot;
mod soak;

use std::path::{Path, PathBuf};

use anyhow::Result;

use crate::frame::{self, FrameCaches, FrameSettings, RenderedFrame};
use crate::job::{Job, Overrides};
use crate::renderer::{Renderer, DEFAULT_HDR_FORMAT};
use crate::vk::{ContextOptions, Executor, FrameTimings};

#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct BenchArgs {
    /// Scene file; default: the built-in scene (ignored with --accuracy, which uses --scenes).
    scene: Option<PathBuf>,
    #[cfg_attr(feature = "cli", command(flatten))]
    overrides: Overrides,
    /// Run time against error on the reference scenes instead of frame time against load.
    #[cfg_attr(feature = "cli", arg(long))]
    accuracy: bool,
    /// Measure the calibration that `render --budget-ms` and `--target-error` choose from
    /// (the reference scenes over a grid of configurations) and write it to --calibration.
    #[cfg_attr(feature = "cli", arg(long))]
    calibrate: bool,
    /// What a window's frame costs after a camera move (shadow maps kept) and after an
    /// exposure change (post-processing alone), against a frame that keeps nothing: medians
    /// and ratios as CSV.
    #[cfg_attr(feature = "cli", arg(long))]
    interactive: bool,
    /// The paper's results table: models of 65k to 1.03M triangles at 800x600 and 1280x1024,
    /// SSAA off and 2, 64 lights, each in the paper's configuration and the default one.
    #[cfg_attr(feature = "cli", arg(long))]
    paper: bool,
    /// Render --frames headless frames (default 200) in one process, each from scratch, and
    /// report the resident and device memory after each (a leak shows as growth).
    #[cfg_attr(feature = "cli", arg(long))]
    soak: bool,
    /// Environment maps at the device's limits (the widest image, and without --quick the
    /// largest map the loader accepts at that width): time, memory and a finite image.
    #[cfg_attr(feature = "cli", arg(long))]
    limits: bool,
    /// --paper: print one JSON object (device and rows) instead of CSV.
    #[cfg_attr(feature = "cli", arg(long))]
    json: bool,
    /// --calibrate: the calibration file to write.
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE.json", default_value = crate::budget::DEFAULT_CALIBRATION))]
    calibration: PathBuf,
    /// A small sweep (well under a minute on 2 CPU cores with lavapipe) instead of the full one.
    #[cfg_attr(feature = "cli", arg(long))]
    quick: bool,
    /// Timed frames per configuration, after one untimed frame that makes its plan and
    /// memory; the median is reported (default: 3; --accuracy: 1, as the error is
    /// deterministic and its large configurations take seconds each).
    #[cfg_attr(feature = "cli", arg(long))]
    frames: Option<usize>,
    /// Write the results as CSV here.
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE.csv"))]
    csv: Option<PathBuf>,
    /// Write log-log plots here (--accuracy also writes FILE-settings.png).
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE.png"))]
    plot: Option<PathBuf>,
    /// --accuracy, --paper: write the Markdown summary tables here.
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE.md"))]
    summary: Option<PathBuf>,
    // Boxed so that the command-line enum stays small (clippy::large_enum_variant).
    #[cfg_attr(feature = "cli", command(flatten))]
    sweep: Box<SweepArgs>,
}

/// What the sweeps cover; each list has a default for the full and the `--quick` sweep.
#[cfg_attr(feature = "cli", derive(clap::Args))]
struct SweepArgs {
    /// Light counts to sweep (default: 4,16,64,256,1024; --accuracy: 4,8,...,1024).
    #[cfg_attr(feature = "cli", arg(long, value_delimiter = ','))]
    sweep_lights: Option<Vec<u32>>,
    /// Output widths to sweep; the height keeps the scene's aspect ratio (default: 128,256,512,1024).
    #[cfg_attr(feature = "cli", arg(long, value_delimiter = ','))]
    sweep_width: Option<Vec<u32>>,
    /// --paper: output sizes, WIDTHxHEIGHT (default: 800x600,1280x1024; --quick: 800x600).
    #[cfg_attr(feature = "cli", arg(long, value_delimiter = ',', value_parser = paper::parse_size))]
    sweep_size: Option<Vec<(u32, u32)>>,
    /// Models to sweep for the triangle count (default: spot, beast, ogre and beast-x16 from
    /// ../shared/assets/models; absent ones are skipped; --paper: beast, nefertiti, ogre and
    /// beast-x16, each required).
    #[cfg_attr(feature = "cli", arg(long, value_delimiter = ','))]
    sweep_models: Option<Vec<PathBuf>>,
    /// G-buffer layouts, one curve each.
    #[cfg_attr(
        feature = "cli",
        arg(long, value_delimiter = ',', default_value = "lean,paper")
    )]
    sweep_gbuffer: Vec<String>,
    /// --accuracy: reference scenes (default: every tests/reference/*.toml with an .exr beside it).
    #[cfg_attr(feature = "cli", arg(long, value_delimiter = ','))]
    scenes: Option<Vec<PathBuf>>,
    /// --accuracy: light methods, one curve each (default: all).
    #[cfg_attr(feature = "cli", arg(long, value_delimiter = ','))]
    methods: Option<Vec<String>>,
    /// --accuracy: batch sizes tried with median cut besides all lights in one pass.
    #[cfg_attr(feature = "cli", arg(long, value_delimiter = ','))]
    sweep_batch: Option<Vec<u32>>,
    /// --accuracy: shadow-map sizes tried with median cut besides the scene's.
    #[cfg_attr(feature = "cli", arg(long, value_delimiter = ','))]
    sweep_shadow_res: Option<Vec<u32>>,
    /// --accuracy: SSAA factors tried with median cut besides the scene's (--paper: the SSAA
    /// factors of the table, default 1,2).
    #[cfg_attr(feature = "cli", arg(long, value_delimiter = ','))]
    sweep_ssaa: Option<Vec<u32>>,
    /// --accuracy: further settings to sweep, each a label as the CSV writes it, separated
    /// by ';' (e.g. "median-cut, maps 8;median-cut, maps 8, accumulate 4"; ", converged":
    /// a mean until it has converged, as a plain `render` makes it).
    #[cfg_attr(feature = "cli", arg(long, value_delimiter = ';'))]
    sweep_settings: Option<Vec<String>>,
    /// --accuracy: only one curve per method, none of median cut's batch, shadow or SSAA variants.
    #[cfg_attr(feature = "cli", arg(long))]
    methods_only: bool,
    /// --accuracy: redraw the plots and summary of an earlier sweep from its CSV, rendering nothing.
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE.csv"))]
    replot: Option<PathBuf>,
    /// --accuracy: Mitsuba's time against error (CSV of tools/mitsuba_time_to_error.py), for
    /// the time Mitsuba needs to reach the renderer's error.
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE.csv"))]
    mitsuba_csv: Option<PathBuf>,
}

pub fn run(args: BenchArgs, options: ContextOptions) -> Result<()> {
    if let (true, Some(csv)) = (args.accuracy, &args.sweep.replot) {
        return accuracy::replot(&args, csv);
    }
    let renderer = Renderer::new(&options, DEFAULT_HDR_FORMAT)?;
    if args.calibrate {
        calibrate::run(&args, &renderer, &args.calibration)
    } else if args.accuracy {
        accuracy::run(&args, &renderer)
    } else if args.interactive {
        interactive::run(&args, &renderer)
    } else if args.paper {
        paper::run(&args, &renderer)
    } else if args.soak {
        soak::run(&args, &renderer)
    } else if args.limits {
        limits::run(&args, &renderer)
    } else {
        performance::run(&args, &renderer)
    }
}

/// One configuration's first frame (for its image) and median times.
struct Measured {
    frame: RenderedFrame,
    gpu_ms: f64,
    wall_ms: f64,
    /// GPU time of each [`Stage`], in [`Stage::ALL`] order.
    stage_ms: [f64; 4],
}

/// Groups of passes whose GPU times the performance sweep reports apart (on lavapipe the passes
/// run one after another, so they add up to the frame).
#[derive(Clone, Copy)]
enum Stage {
    ShadowMaps,
    GBuffer,
    LightBatches,
    Coverage,
}

impl Stage {
    const ALL: [Stage; 4] = [
        Stage::ShadowMaps,
        Stage::GBuffer,
        Stage::LightBatches,
        Stage::Coverage,
    ];

    /// The names of its passes start with this (see `src/passes/`; the shadow stage includes
    /// the filtering of pre-filtered maps, `shadow_moments_*`, the coverage stage the
    /// coverage pass and its resolve).
    fn pass_prefix(self) -> &'static str {
        match self {
            Stage::ShadowMaps => "shadow_",
            Stage::GBuffer => "gbuffer",
            Stage::LightBatches => "light_batch",
            Stage::Coverage => "coverage",
        }
    }

    fn ms(self, timings: &FrameTimings) -> f64 {
        let prefix = self.pass_prefix();
        timings
            .passes
            .iter()
            .filter(|(name, _)| name.starts_with(prefix))
            .map(|(_, ms)| ms)
            .sum()
    }
}

/// Untimed frames before the timed ones: the first frame of a configuration makes its plan
/// and its transient memory (on lavapipe its first use of freshly mapped memory cost the
/// default scene's frame about 1.7x a warm one), which every later frame of a window, and
/// every timed render of Mitsuba's (`tools/mitsuba_time_to_error.py`), finds made.
pub(crate) const WARM_UP_FRAMES: usize = 1;

/// Uploads `job` and renders it `frames` times (at least once) after [`WARM_UP_FRAMES`]
/// untimed ones: the median times of the warm frames, each of which still runs every pass.
fn measure(
    renderer: &Renderer,
    job: &Job,
    settings: &FrameSettings,
    frames: usize,
) -> Result<Measured> {
    let (frame, mut timings) =
        render_frames(renderer, job, settings, WARM_UP_FRAMES + frames.max(1))?;
    timings.drain(..WARM_UP_FRAMES);
    let median_of = |time: &dyn Fn(&FrameTimings) -> f64| {
        median(&mut timings.iter().map(time).collect::<Vec<_>>())
    };
    Ok(Measured {
        frame,
        gpu_ms: median_of(&|t| t.gpu_total_ms),
        wall_ms: median_of(&|t| t.wall_ms),
        stage_ms: Stage::ALL.map(|stage| median_of(&|t| stage.ms(t))),
    })
}

/// Uploads `job`, renders it `frames` times (at least once) on one executor and frees it
/// again: the first frame and every frame's timings.
fn render_frames(
    renderer: &Renderer,
    job: &Job,
    settings: &FrameSettings,
    frames: usize,
) -> Result<(RenderedFrame, Vec<FrameTimings>)> {
    let mut scene = job.upload(renderer, settings)?;
    let mut timings = Vec::new();
    let mut first = None;
    let mut result = Ok(());
    // One executor for every frame: the first makes the plan and the transient images, the
    // others reuse them (and still run every pass: nothing else is kept).
    let mut executor = Executor::new();
    for _ in 0..frames.max(1) {
        let mut caches = FrameCaches {
            shadows: None,
            mean: None,
            executor: Some(&mut executor),
        };
        match frame::render_cached(renderer, &scene, settings, &mut caches) {
            Ok(frame) => {
                timings.push(frame.timings.clone());
                first.get_or_insert(frame);
            }
            Err(e) => {
                result = Err(e);
                break;
            }
        }
    }
    executor.destroy(&renderer.ctx);
    scene.destroy(&renderer.ctx);
    result?;
    Ok((first.expect("at least one frame rendered"), timings))
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// Prints `rows` (a CSV header and lines) and writes them to `path` when given.
fn emit_csv(rows: &[String], path: Option<&Path>) -> Result<()> {
    for row in rows {
        println!("{row}");
    }
    if let Some(path) = path {
        crate::output::write_atomically(path, |tmp| {
            Ok(std::fs::write(tmp, rows.join("\n") + "\n")?)
        })?;
    }
    Ok(())
}
