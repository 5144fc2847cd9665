//! The command line of `probelight view` (plain settings; clap only with the `cli` feature).

use std::path::PathBuf;

use crate::job::Overrides;

/// The options of `probelight view`.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct ViewArgs {
    /// Scene file (TOML); default: the built-in scene.
    pub scene: Option<PathBuf>,
    #[cfg_attr(feature = "cli", command(flatten))]
    pub overrides: Overrides,
    /// Render this many frames, print their mean time and exit (tests, profiling).
    #[cfg_attr(feature = "cli", arg(long, value_name = "N"))]
    pub frames: Option<u32>,
    /// Turn the camera this many degrees about the target after every frame (scripted runs).
    #[cfg_attr(feature = "cli", arg(long, value_name = "DEG"))]
    pub orbit: Option<f32>,
    /// While the view stands still, refine it for up to K frames (each with a new sub-pixel
    /// jitter and light set, averaged), stopping earlier where the mean has converged;
    /// 1 = no refinement.
    #[cfg_attr(feature = "cli", arg(long, value_name = "K", default_value_t = super::DEFAULT_REFINEMENT_FRAMES))]
    pub accumulate: u32,
    /// Print one JSON object at exit: the window size and each frame's wall and GPU time with
    /// its passes, `{"width","height","frames":[{"wall_ms","gpu_ms","passes":[{"name","gpu_ms"}]}]}`,
    /// and the last still view's `"convergence"` (as `render --json` gives it, or null).
    #[cfg_attr(feature = "cli", arg(long))]
    pub json: bool,
    /// At exit, write every timed frame as Chrome trace / Perfetto JSON: the GPU passes at
    /// their timestamps, the CPU's recording and submission, a marker per frame (frames in
    /// flight show where they overlap); a FILE.png: a picture of that timeline.
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE.json"))]
    pub trace: Option<PathBuf>,
    /// At exit, write the last presented image as a PNG (scripted runs: with `--frames N`).
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE.png"))]
    pub screenshot: Option<PathBuf>,
    /// Start without the overlay (frame rate, per-pass GPU times, memory and controls); F1
    /// shows and hides it.
    #[cfg_attr(feature = "cli", arg(long))]
    pub no_ui: bool,
    /// Wait for the display's refresh (on: FIFO) or not (off: MAILBOX or IMMEDIATE where the
    /// window system has them).
    #[cfg_attr(feature = "cli", arg(long, value_name = "on|off", default_value = "on", action = clap::ArgAction::Set, value_parser = parse_on_off))]
    pub vsync: bool,
}

/// `on` or `off`.
#[cfg(feature = "cli")]
fn parse_on_off(value: &str) -> Result<bool, String> {
    match value {
        "on" => Ok(true),
        "off" => Ok(false),
        other => Err(format!("expected on or off, got '{other}'")),
    }
}
