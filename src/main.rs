//! The `probelight` command line: render, view, lights, bench, graph, compare.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{anyhow, bail, Context as _, Result};
use clap::{Parser, Subcommand};

use probelight::accumulate;
use probelight::budget;
use probelight::env::{extract_lights, EnvMap, Hemisphere, Method};
use probelight::frame::{self, Output};
use probelight::job::{Job, Overrides};
use probelight::output::{output_kind, write_atomically, write_hdr_exr, write_ldr_png};
use probelight::profile;
use probelight::renderer::Renderer;
use probelight::vk::{ContextOptions, CpuScope, DeviceInfo};

mod fuzz_command;
mod renderdoc_capture;

#[derive(Parser)]
#[command(
    name = "probelight",
    version,
    about = "Real-time HDR image-based lighting with deferred shading (Horsch 2008) on Vulkan"
)]
struct Cli {
    /// Vulkan device: an index or part of its name (default: a discrete GPU if there is one).
    #[arg(long, global = true)]
    device: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene headless to an .exr (linear HDR) or .png (tone-mapped) file.
    Render(RenderArgs),
    /// Show a scene in a window: drag to orbit, wheel to zoom, S/G shadows/glow, +/- exposure, Esc quits.
    View(probelight::view::ViewArgs),
    /// Extract lights from an environment map; print, plot or write them.
    Lights(LightsArgs),
    /// Write the compiled render graph of a scene as Graphviz DOT or JSON.
    Graph(GraphArgs),
    /// Timed runs: frame time against lights, resolution and triangles.
    Bench(probelight::bench::BenchArgs),
    /// Compare two EXR images (relMSE, RMSE, FLIP).
    Compare(CompareArgs),
    /// Mutation-fuzz the loaders (.hdr, .exr, glTF, scene files) and the map-to-lights path.
    Fuzz(fuzz_command::FuzzArgs),
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (TOML); default: the built-in scene.
    scene: Option<PathBuf>,
    #[command(flatten)]
    overrides: Overrides,
    /// Output file: .exr (linear HDR as it enters tone mapping) or .png (tone-mapped sRGB).
    #[arg(long, default_value = "probelight.png")]
    out: PathBuf,
    /// Per-pass GPU and CPU timings as Chrome trace / Perfetto JSON (a FILE.png: a picture of
    /// the timeline).
    #[arg(long, value_name = "FILE.json")]
    trace: Option<PathBuf>,
    /// The frame's compiled render graph as Graphviz DOT, each pass labelled with its GPU time.
    #[arg(long, value_name = "FILE.dot")]
    dot: Option<PathBuf>,
    /// Print a machine-readable summary on stdout.
    #[arg(long)]
    json: bool,
    /// Count each pass's primitives, vertex and fragment shader invocations (pipeline
    /// statistics) into --json, --trace and --dot, where the device has the queries (of one
    /// frame).
    #[arg(long, conflicts_with = "accumulate")]
    stats: bool,
    /// Capture the rendered frame when running under RenderDoc (an in-application capture).
    #[arg(long, conflicts_with = "accumulate")]
    renderdoc_capture: bool,
    /// Write a G-buffer target or a shadow map instead of the shaded image (a .png): depth,
    /// normal, facet-normal, base-colour, roughness-metallic, reflection, shadow-map:N,
    /// glow-level:N or shadow-lookups.
    #[arg(long, value_name = "NAME", conflicts_with = "accumulate")]
    debug_view: Option<probelight::passes::debug_view::DebugView>,
    /// Write the mean of K still frames, each with a new sub-pixel jitter and light set
    /// (progressive refinement; 1 = a plain frame; default: until the mean has converged, at
    /// most 64 frames, or 1 with --debug-view, --renderdoc-capture, --stats, --budget-ms or
    /// --target-error).
    #[arg(long, value_name = "K")]
    accumulate: Option<u32>,
    /// Choose lights, shadow maps, shadow resolution and SSAA for the least error within T ms
    /// per frame on this device (from --calibration).
    #[arg(
        long,
        value_name = "T",
        conflicts_with = "target_error",
        allow_negative_numbers = true
    )]
    budget_ms: Option<f64>,
    /// Choose the fastest configuration whose typical relMSE reaches E (from --calibration).
    #[arg(long, value_name = "E", allow_negative_numbers = true)]
    target_error: Option<f64>,
    /// The calibration that --budget-ms and --target-error choose from (`bench --calibrate`).
    #[arg(long, value_name = "FILE.json", default_value = probelight::budget::DEFAULT_CALIBRATION)]
    calibration: PathBuf,
}

#[derive(clap::Args)]
struct LightsArgs {
    /// Environment map (.hdr or .exr).
    #[arg(long)]
    env: PathBuf,
    #[arg(long, default_value_t = 64)]
    lights: usize,
    #[arg(long, default_value = "median-cut")]
    method: String,
    #[arg(long, default_value = "upper")]
    hemisphere: String,
    /// Rotation of the map about +Y in degrees (as `environment.rotation_deg`).
    #[arg(long, default_value_t = 0.0)]
    rotation_deg: f32,
    /// Scale of the map (as `environment.intensity`).
    #[arg(long, default_value_t = 1.0)]
    intensity: f32,
    #[arg(long)]
    json: bool,
    /// Draw the lights over the tone-mapped map (PNG).
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Write the map exactly as the renderer uses it (cleaned, scaled, rotated) as EXR: the
    /// input for reference renders.
    #[arg(long, value_name = "FILE.exr")]
    write_map: Option<PathBuf>,
}

#[derive(clap::Args)]
struct GraphArgs {
    scene: Option<PathBuf>,
    #[command(flatten)]
    overrides: Overrides,
    /// Write Graphviz DOT here.
    #[arg(long, value_name = "FILE")]
    dot: Option<PathBuf>,
    /// Print the compiled plan as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Output the frame reads back: png (tone-mapped) or exr (HDR, tone mapping culled).
    #[arg(long, default_value = "png")]
    output: String,
}

#[derive(clap::Args)]
struct CompareArgs {
    image: PathBuf,
    reference: PathBuf,
    #[arg(long, default_value_t = 1.0)]
    exposure: f32,
    /// Also write where the error sits, as a PNG: red where IMAGE is brighter than REFERENCE,
    /// blue where darker, saturated at a 25% error per pixel.
    #[arg(long, value_name = "FILE.png")]
    error_map: Option<PathBuf>,
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    probelight::decoder_guard::install_quiet_hook();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("probelight: {}", probelight::error_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// `--json`'s "stats": whether each pass's counters are there, or why not.
fn statistics_status(asked: bool, available: bool) -> &'static str {
    match (asked, available) {
        (false, _) => "not asked for (--stats)",
        (true, true) => "counted: each pass's \"stats\"",
        (true, false) => "not available: the device has no pipeline-statistics queries",
    }
}

fn scope(name: &'static str, start: Instant, end: Instant) -> CpuScope {
    CpuScope { name, start, end }
}

fn context_options(device: Option<String>) -> ContextOptions {
    let mut options = ContextOptions::from_environment();
    if device.is_some() {
        options.device = device;
    }
    options
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render(args) => render(args, cli.device),
        Command::View(args) => probelight::view::run(&args, context_options(cli.device)),
        Command::Lights(args) => lights(args),
        Command::Graph(args) => graph(args, cli.device),
        Command::Bench(args) => probelight::bench::run(args, context_options(cli.device)),
        Command::Compare(args) => compare(args),
        Command::Fuzz(args) => fuzz_command::run(args),
    }
}

fn render(args: RenderArgs, device: Option<String>) -> Result<()> {
    let output = output_kind(&args.out)?;
    if args.debug_view.is_some() && output != Output::Ldr {
        bail!(
            "{}: --debug-view writes a .png (the view is not an HDR image)",
            args.out.display()
        );
    }
    let frames_asked = still_frames(&args);
    accumulate::check_frames(frames_asked.at_most())?;
    let preparing = Instant::now();
    let (job, chosen) = prepare_with_target(&args)?;
    let mut settings = job.settings(output)?;
    settings.pipeline_statistics = args.stats;
    settings.debug_view = args.debug_view;
    let prepared = Instant::now();
    let renderer = Renderer::new(
        &context_options(device),
        probelight::renderer::DEFAULT_HDR_FORMAT,
    )?;
    let uploading = Instant::now();
    let (frame, mut each_frame, convergence) = if frames_asked.at_most() > 1 {
        let bar = probelight::progress::bar(u64::from(frames_asked.at_most()), "accumulating");
        let accumulated = accumulate::render_accumulated(
            &renderer,
            &job,
            &settings,
            (frames_asked, false),
            |k| bar.set_position(u64::from(k)),
        );
        bar.finish_and_clear();
        let accumulated = accumulated?;
        (
            accumulated.mean,
            accumulated.frames,
            accumulated.convergence,
        )
    } else {
        let mut scene = job.upload(&renderer, &settings)?;
        let uploaded = Instant::now();
        let capture = args
            .renderdoc_capture
            .then(renderdoc_capture::Capture::begin)
            .flatten();
        let result = frame::render(&renderer, &scene, &settings);
        if let Some(capture) = capture {
            capture.end();
        }
        scene.destroy(&renderer.ctx);
        let mut frame = result?;
        frame
            .timings
            .cpu_scopes
            .insert(0, scope("upload", uploading, uploaded));
        let timings = vec![frame.timings.clone()];
        (frame, timings, None)
    };
    let frames = each_frame.len();
    // The trace's CPU track starts with loading the scene and extracting its lights, then
    // opening the device and building every pipeline.
    each_frame[0].cpu_scopes.splice(
        0..0,
        [
            scope("scene, map and lights", preparing, prepared),
            scope("device and pipelines", prepared, uploading),
        ],
    );
    renderer.ctx.check_validation()?;
    match output {
        Output::Hdr => write_hdr_exr(&args.out, frame.width, frame.height, &frame.hdr_rgb)?,
        Output::Ldr => write_ldr_png(&args.out, frame.width, frame.height, &frame.ldr_rgba)?,
    }
    let device = DeviceInfo::of(&renderer.ctx);
    if let Some(trace) = &args.trace {
        profile::write_trace(trace, &each_frame, &device)?;
    }
    if let Some(dot) = &args.dot {
        let text = frame.plan.to_dot(Some(&profile::dot_notes(&frame.timings)));
        write_atomically(dot, |tmp| Ok(std::fs::write(tmp, text)?))?;
    }
    if args.json {
        let summary = serde_json::json!({
            "out": args.out,
            "width": frame.width,
            "height": frame.height,
            "lights": job.lights.lights.len(),
            "shadow_maps": settings.shadow_maps.min(job.lights.lights.len() as u32),
            "ssaa": settings.ssaa,
            "accumulate": frames,
            "convergence": accumulate::Convergence::json(convergence),
            "chosen": chosen,
            "method": job.method.name(),
            "triangles": job.scene.triangle_count(),
            "gbuffer_triangles": frame.gbuffer_triangles,
            "gpu_ms": frame.timings.gpu_total_ms,
            "wall_ms": frame.timings.wall_ms,
            "passes": profile::passes_json(&frame.timings),
            "stats": statistics_status(args.stats, renderer.ctx.pipeline_statistics),
            "memory": frame.plan.memory,
            "device": device,
        });
        println!("{summary}");
    } else {
        eprintln!(
            "wrote {} ({}x{}, {} lights, {} {}, {:.1} ms GPU)",
            args.out.display(),
            frame.width,
            frame.height,
            job.lights.lights.len(),
            frames,
            if frames == 1 { "frame" } else { "frames" },
            frame.timings.gpu_total_ms
        );
    }
    Ok(())
}

/// How many frames `render` accumulates: `--accumulate`, else one where a single frame is
/// what is asked for (a debug view, a RenderDoc capture, pipeline statistics, a configuration
/// chosen for one frame's time or error), else [`accumulate::RENDER_FRAMES`] (until the mean
/// has converged).
fn still_frames(args: &RenderArgs) -> accumulate::Frames {
    let one_frame = args.debug_view.is_some()
        || args.renderdoc_capture
        || args.stats
        || args.budget_ms.is_some()
        || args.target_error.is_some();
    match args.accumulate {
        Some(frames) => accumulate::Frames::Exactly(frames),
        None if one_frame => accumulate::Frames::Exactly(1),
        None => accumulate::RENDER_FRAMES,
    }
}

/// The job, with the configuration `--budget-ms` or `--target-error` chose applied to it.
fn prepare_with_target(args: &RenderArgs) -> Result<(Job, Option<budget::Choice>)> {
    if let Some(ms) = args.budget_ms {
        budget::check_budget_ms(ms)?;
    }
    if let Some(e) = args.target_error {
        budget::check_target_error(e)?;
    }
    let job = Job::prepare(args.scene.as_deref(), &args.overrides)?;
    enum Target {
        TimeMs(f64),
        RelMse(f64),
    }
    let target = match (args.budget_ms, args.target_error) {
        (None, None) => return Ok((job, None)),
        (Some(ms), _) => Target::TimeMs(ms),
        (None, Some(e)) => Target::RelMse(e),
    };
    let calibration = budget::Calibration::load(&args.calibration)?;
    let sides = calibration.configs.iter().map(|c| c.config.shadow_res);
    let load = budget::Load::of(&job, sides);
    let choice = match target {
        Target::TimeMs(ms) => calibration.for_budget(ms, &load)?,
        Target::RelMse(e) => calibration.for_target_error(e, &load)?,
    };
    let c = choice.config;
    let overrides = Overrides {
        lights: Some(c.lights),
        shadow_maps: Some(c.shadow_maps),
        shadow_res: Some(c.shadow_res),
        ssaa: Some(c.ssaa),
        ..args.overrides.clone()
    };
    log::info!(
        "chose {c:?}: predicted {:.1} ms, relMSE {:.4}",
        choice.predicted_ms,
        choice.predicted_rel_mse
    );
    Ok((
        Job::prepare(args.scene.as_deref(), &overrides)?,
        Some(choice),
    ))
}

fn lights(args: LightsArgs) -> Result<()> {
    let method: Method = args.method.parse().map_err(|e| anyhow!("--method: {e}"))?;
    let hemisphere: Hemisphere = args
        .hemisphere
        .parse()
        .map_err(|e| anyhow!("--hemisphere: {e}"))?;
    let (map, report) = EnvMap::load(&args.env)?;
    if !report.is_clean() {
        log::warn!("{}: {report}", args.env.display());
    }
    let map = map.scaled(args.intensity).rotated_y(args.rotation_deg);
    if let Some(path) = &args.write_map {
        map.write_exr(path)?;
    }
    let set = extract_lights(&map, args.lights, method, hemisphere);
    if let Some(plot) = &args.plot {
        probelight::env::plot_lights(&map, &set, plot)?;
    }
    if args.json {
        println!("{}", set.to_json());
    } else {
        for l in &set.lights {
            println!(
                "{:+.6} {:+.6} {:+.6}   {:.6e} {:.6e} {:.6e}",
                l.dir.x, l.dir.y, l.dir.z, l.rgb[0], l.rgb[1], l.rgb[2]
            );
        }
    }
    Ok(())
}

fn graph(args: GraphArgs, device: Option<String>) -> Result<()> {
    let output = match args.output.as_str() {
        "png" => Output::Ldr,
        "exr" => Output::Hdr,
        other => return Err(anyhow!("--output: expected png or exr, got '{other}'")),
    };
    let job = Job::prepare(args.scene.as_deref(), &args.overrides)?;
    let settings = job.settings(output)?;
    let renderer = Renderer::new(
        &context_options(device),
        probelight::renderer::DEFAULT_HDR_FORMAT,
    )?;
    let mut scene = job.upload(&renderer, &settings)?;
    let declared = frame::declare(&renderer, &scene, &settings, &mut Default::default());
    let compiled =
        declared.and_then(|declared| frame::compile(&renderer, declared.graph, &settings, None));
    scene.destroy(&renderer.ctx);
    let compiled = compiled?;
    if let Some(dot) = &args.dot {
        let text = compiled.plan.to_dot(None);
        write_atomically(dot, |tmp| {
            std::fs::write(tmp, text).with_context(|| format!("{}: cannot write", dot.display()))
        })?;
    }
    if args.json || args.dot.is_none() {
        println!(
            "{}",
            serde_json::to_string_pretty(&compiled.plan.to_json())?
        );
    }
    Ok(())
}

fn compare(args: CompareArgs) -> Result<()> {
    use probelight::metrics;
    if let Some(path) = &args.error_map {
        probelight::output::require_png(path, "--error-map")?;
    }
    let (c, image, reference) =
        metrics::read_and_compare_exr_files(&args.image, &args.reference, args.exposure)?;
    println!("{c}");
    if let Some(path) = &args.error_map {
        // The comparison checked both images.
        let map = metrics::error_map(&image, &reference)?;
        println!(
            "worst 1% of pixels: {:.0}% of the relMSE, worst 10%: {:.0}%",
            100.0 * map.share_of_worst(0.01),
            100.0 * map.share_of_worst(0.1)
        );
        probelight::output::write_ldr_png(
            path,
            map.width as u32,
            map.height as u32,
            &map.to_rgba8(),
        )?;
    }
    Ok(())
}
