//! `probelight view` through the real binary: frames in a window on a virtual X display (Xvfb)
//! with the validation layer on, a session driven by synthetic input (xdotool), a file
//! dragged onto the window (an XDND source of the test's own, `view/xdnd.rs`), and a clean
//! one-line failure without a display.

mod common;
#[path = "view/xdnd.rs"]
mod xdnd;

use std::path::Path;
use std::process::{Command, Output};
use std::sync::Mutex;

const PROBELIGHT: &str = env!("CARGO_BIN_EXE_probelight");

/// Held while an `xvfb-run -a` runs: two started at once can pick the same display.
static XVFB: Mutex<()> = Mutex::new(());

/// `program` with the validation layer on and llvmpipe on two threads (as the other GPU tests).
fn validated(program: &str) -> Command {
    let mut command = Command::new(program);
    command
        .env("PROBELIGHT_VALIDATION", "1")
        .env("LP_NUM_THREADS", "2");
    command
}

/// Runs `xvfb-run -a ARGS` (validated), one at a time; checks that it succeeded with no panic
/// and no validation message, and returns its stderr.
fn xvfb_run(args: &[&str], extra_env: &[(&str, &str)]) -> String {
    xvfb_run_output(args, extra_env).1
}

/// [`xvfb_run`], returning stdout and stderr.
fn xvfb_run_output(args: &[&str], extra_env: &[(&str, &str)]) -> (String, String) {
    let _one_at_a_time = XVFB.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let run = || {
        validated("xvfb-run")
            .args(["-a", "-s", "-screen 0 640x480x24"])
            .args(args)
            .envs(extra_env.iter().copied())
            .output()
            .expect("run xvfb-run")
    };
    let mut output = run();
    // Once in a cold CI run the program could not connect to the display xvfb-run had just
    // started (before any window, so before a session's script changed anything): that is
    // the display server's failure, not the program's, and it gets one more try.
    if !output.status.success() && stderr_of(&output).contains("cannot connect to the display") {
        eprintln!("xvfb-run: no connection to its display; trying once more");
        output = run();
    }
    let stderr = stderr_of(&output);
    assert!(
        output.status.success(),
        "{args:?} failed ({:?}): {stderr}",
        output.status
    );
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    assert!(
        !stderr.contains("vulkan validation"),
        "{args:?}: validation messages: {stderr}"
    );
    (String::from_utf8_lossy(&output.stdout).into_owned(), stderr)
}

fn stderr_of(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|path| {
        std::env::split_paths(&path).any(|dir| Path::new(&dir).join(program).is_file())
    })
}

#[test]
fn without_a_display_view_fails_with_one_line() {
    let output = validated(PROBELIGHT)
        .args(["view", "--frames", "1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .expect("run probelight");
    let stderr = stderr_of(&output);
    assert_eq!(
        output.status.code(),
        Some(1),
        "exit status {:?}; stderr: {stderr}",
        output.status
    );
    assert!(!stderr.contains("panicked"), "panicked: {stderr}");
    let lines: Vec<_> = stderr
        .lines()
        .filter(|l| l.starts_with("probelight:"))
        .collect();
    assert_eq!(lines.len(), 1, "expected one error line: {stderr}");
    assert!(
        lines[0].contains("DISPLAY"),
        "the error says what is missing: {stderr}"
    );
}

/// A lost surface (simulated at the third acquisition: a real loss cannot be provoked on a
/// virtual display) is recovered: the view makes a new surface and swapchain and renders all
/// its frames, without a validation message.
#[test]
fn a_lost_surface_is_replaced_and_the_frames_go_on() {
    if !on_path("xvfb-run") {
        common::missing_input("xvfb-run (Debian packages xvfb and xauth; tools/setup.sh)");
        return;
    }
    let args = ["view", "--frames", "5", "--width", "64", "--height", "48"];
    let small = ["--lights", "4", "--shadow-res", "256", "--orbit", "5"];
    let stderr = xvfb_run(
        &[&[PROBELIGHT][..], &args, &small].concat(),
        &[
            ("RUST_LOG", "warn,probelight::vk::swapchain=debug"),
            ("PROBELIGHT_TEST_LOSE_SURFACE", "3"),
        ],
    );
    assert!(
        stderr.contains("the window's surface was lost"),
        "no recovery: {stderr}"
    );
    assert_eq!(
        stderr.matches("swapchain: ").count(),
        2,
        "one swapchain before the loss, one after: {stderr}"
    );
    assert!(
        stderr.contains("view: 5 frames"),
        "no frame report: {stderr}"
    );
}

#[test]
fn three_frames_in_a_virtual_window() {
    if !on_path("xvfb-run") {
        common::missing_input("xvfb-run (Debian packages xvfb and xauth; tools/setup.sh)");
        return;
    }
    for args in [
        &[
            "--width",
            "96",
            "--height",
            "64",
            "--lights",
            "8",
            "--shadow-res",
            "256",
        ][..],
        &[
            "--width",
            "80",
            "--height",
            "48",
            "--lights",
            "4",
            "--ssaa",
            "2",
            "--no-glow",
            "--no-shadows",
            "--vsync",
            "off",
        ],
    ] {
        let stderr = xvfb_run(
            &[&[PROBELIGHT, "view", "--frames", "3"], args].concat(),
            &[("RUST_LOG", "warn,probelight::vk::swapchain=debug")],
        );
        assert!(
            stderr.contains("view: 3 frames"),
            "{args:?}: no frame report: {stderr}"
        );
        // Xvfb's surface has MAILBOX and IMMEDIATE besides FIFO.
        let unpaced = stderr.contains("MAILBOX") || stderr.contains("IMMEDIATE");
        assert_eq!(
            unpaced,
            args.contains(&"off"),
            "{args:?}: the present mode: {stderr}"
        );
    }
}

/// `--screenshot` writes the last presented image, at the window's size; a screenshot path
/// that is not a PNG is refused in one line before a window opens, and nothing is written.
/// The overlay is in the presented image unless `--no-ui` starts without it.
#[test]
fn a_scripted_run_writes_its_last_frame() {
    if !on_path("xvfb-run") {
        common::missing_input("xvfb-run (Debian packages xvfb and xauth; tools/setup.sh)");
        return;
    }
    let dir = common::temp_dir("view-screenshot");
    let shot = dir.join("shot.png");
    let small = [
        "--width",
        "96",
        "--height",
        "64",
        "--lights",
        "4",
        "--shadow-res",
        "256",
    ];
    let run = [
        PROBELIGHT,
        "view",
        "--frames",
        "3",
        "--no-ui",
        "--screenshot",
    ];
    xvfb_run(&[&run[..], &[shot.to_str().unwrap()], &small].concat(), &[]);
    let image = image::open(&shot).expect("a PNG").to_rgba8();
    assert_eq!((image.width(), image.height()), (96, 64));
    let first = image.get_pixel(0, 0);
    assert!(image.pixels().any(|p| p != first), "a uniform screenshot");
    let with_overlay = dir.join("overlay.png");
    let shown = [PROBELIGHT, "view", "--frames", "3", "--screenshot"];
    xvfb_run(
        &[&shown[..], &[with_overlay.to_str().unwrap()], &small].concat(),
        &[],
    );
    let overlay = image::open(&with_overlay).expect("a PNG").to_rgba8();
    assert_eq!((overlay.width(), overlay.height()), (96, 64));
    let differing = image
        .pixels()
        .zip(overlay.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differing > 96 * 64 / 4,
        "the overlay changed only {differing} pixels"
    );
    let jpeg = dir.join("shot.jpg");
    // Refused before a display is needed.
    let output = validated(PROBELIGHT)
        .args([&run[1..], &[jpeg.to_str().unwrap()], &small].concat())
        .output()
        .expect("run probelight");
    let stderr = stderr_of(&output);
    assert!(
        !output.status.success() && stderr.trim().lines().count() == 1,
        "{stderr}"
    );
    assert!(
        stderr.contains("shot.jpg: --screenshot writes a .png"),
        "{stderr}"
    );
    assert!(!jpeg.exists());
}

/// A shell script for `sh -c SCRIPT BINARY ARG` (`$0` the binary, `$1` ARG): `start` launches
/// the view in the background (`& pid=$!`), then the script waits for its window (`$wid`),
/// runs `body` (xdotool input) and waits for the view to exit.
fn window_session(start: &str, body: &str) -> String {
    format!(
        r#"{start}
for i in $(seq 100); do
  wid=$(xdotool search --name '^probelight' 2>/dev/null | head -1)
  [ -n "$wid" ] && break
  sleep 0.2
done
[ -n "$wid" ] || {{ kill $pid; echo "no window appeared" >&2; exit 90; }}
{body}
wait $pid
"#
    )
}

/// Runs a [`window_session`] under Xvfb with `arg` as `$1` and `RUST_LOG=log`; returns its
/// stderr, or None (a missing input) without xvfb-run or xdotool.
fn drive_window(start: &str, body: &str, arg: &Path, log: &str) -> Option<String> {
    if !on_path("xvfb-run") || !on_path("xdotool") {
        common::missing_input("xvfb-run or xdotool (Debian packages xvfb, xauth, xdotool)");
        return None;
    }
    let script = window_session(start, body);
    let arg = arg.to_str().expect("a UTF-8 path");
    Some(xvfb_run(
        &["sh", "-c", &script, PROBELIGHT, arg],
        &[("RUST_LOG", log)],
    ))
}

/// Drives a window with synthetic input: a click on the overlay, F1 (hides it), drag, wheel,
/// the S/G/+/- keys, F1 and H (the overlay and the key help), P (a screenshot), V twice (debug
/// views), a resize (the
/// swapchain must be rebuilt at the new size), then Esc. `$0` is the binary, `$1` the
/// directory to run in.
const SESSION_START: &str = r#"cd "$1" || exit 91
timeout 120 "$0" view --width 96 --height 64 --lights 4 --shadow-res 256 & pid=$!"#;
const SESSION: &str = r#"
sleep 1
xdotool mousemove --window $wid 20 20 click 1
xdotool windowfocus --sync $wid key F1
xdotool mousemove --window $wid 40 30 mousedown 1
for i in 1 2 3; do xdotool mousemove_relative -- 10 4; sleep 0.1; done
xdotool mouseup 1 click 4 click 5
xdotool windowfocus --sync $wid key s key g key plus key minus key F1 key h key p key v key v
xdotool windowsize --sync $wid 120 90
sleep 2
xdotool key Escape
"#;

#[test]
fn interactive_session_in_a_virtual_window() {
    let dir = common::temp_dir("view-session");
    let log = "warn,probelight::vk::swapchain=debug";
    let Some(stderr) = drive_window(SESSION_START, SESSION, &dir, log) else {
        return;
    };
    let png = image::open(dir.join("probelight-1.png")).expect("P wrote a PNG");
    let (exr, _) =
        probelight::env::EnvMap::load(&dir.join("probelight-1.exr")).expect("and an EXR");
    // Taken at the window's size (before or after the resize that follows the key).
    let size = (png.width() as usize, png.height() as usize);
    assert!(size == (96, 64) || size == (120, 90), "{size:?}");
    assert_eq!((exr.width, exr.height), size);
    assert!(
        exr.texels.iter().any(|t| t[0] > 0.0),
        "a black HDR screenshot"
    );
    assert!(
        stderr.contains("SRGB 96x64"),
        "the first swapchain has the scene's size: {stderr}"
    );
    assert!(
        stderr.contains("SRGB 120x90"),
        "the swapchain was not rebuilt at the new size: {stderr}"
    );
    assert!(stderr.contains(" frames, "), "no frame report: {stderr}");
}

/// A scripted run (`view --frames N --orbit DEG --json --trace t.json`): one JSON object on
/// stdout with the window's size and every frame's times and passes; the orbit changes the
/// image (the G-buffer pass runs every frame, and the last frame differs from the first only
/// by the camera); the trace has every frame's passes at their timestamps, one after another
/// on the queue, and each frame's recording.
#[test]
fn scripted_orbit_reports_every_frame_as_json() {
    if !on_path("xvfb-run") {
        common::missing_input("xvfb-run (Debian packages xvfb and xauth; tools/setup.sh)");
        return;
    }
    let trace = common::temp_dir("view-trace").join("trace.json");
    let (stdout, _) = xvfb_run_output(
        &[
            PROBELIGHT,
            "view",
            "--frames",
            "3",
            "--orbit",
            "10",
            "--json",
            "--trace",
            trace.to_str().unwrap(),
            "--width",
            "72",
            "--height",
            "48",
            "--lights",
            "4",
            "--shadow-res",
            "256",
        ],
        &[],
    );
    let line = stdout.lines().last().expect("a JSON line on stdout");
    let json: serde_json::Value = serde_json::from_str(line).expect("valid JSON");
    assert_eq!(json["width"], 72, "{json}");
    assert_eq!(json["height"], 48, "{json}");
    let frames = json["frames"].as_array().expect("frames");
    assert_eq!(frames.len(), 3, "{json}");
    for frame in frames {
        assert!(
            frame["wall_ms"].as_f64().is_some_and(|ms| ms > 0.0),
            "{frame}"
        );
        assert!(frame["gpu_ms"].as_f64().is_some(), "{frame}");
        let passes = frame["passes"].as_array().expect("passes");
        assert!(passes.iter().any(|p| p["name"] == "gbuffer"), "{frame}");
        assert!(passes.iter().any(|p| p["name"] == "present"), "{frame}");
    }
    let trace: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&trace).unwrap()).expect("trace JSON");
    let events = trace["traceEvents"].as_array().unwrap();
    let of = |cat: &str| {
        events
            .iter()
            .filter(|e| e["cat"] == cat)
            .collect::<Vec<_>>()
    };
    assert_eq!(of("frame").len(), frames.len(), "{trace}");
    assert_eq!(
        of("cpu").iter().filter(|e| e["name"] == "record").count(),
        frames.len()
    );
    let passes: usize = frames
        .iter()
        .map(|f| f["passes"].as_array().unwrap().len())
        .sum();
    let mut gpu: Vec<(f64, f64)> = of("gpu")
        .iter()
        .map(|e| (e["ts"].as_f64().unwrap(), e["dur"].as_f64().unwrap()))
        .collect();
    assert_eq!(gpu.len(), passes, "{trace}");
    gpu.sort_by(|a, b| a.0.total_cmp(&b.0));
    for pair in gpu.windows(2) {
        assert!(
            pair[0].0 + pair[0].1 <= pair[1].0 + 1.0,
            "{pair:?} overlap on one queue"
        );
    }
}

/// The `--json` of a scripted `view` run of `frames` frames with `lights` lights at 64 x 48
/// (and `extra` options).
fn scripted_view(frames: &str, lights: &str, extra: &[&str]) -> serde_json::Value {
    let args = [
        &[
            PROBELIGHT,
            "view",
            "--frames",
            frames,
            "--json",
            "--width",
            "64",
            "--height",
            "48",
            "--lights",
            lights,
            "--shadow-res",
            "256",
        ][..],
        extra,
    ]
    .concat();
    let (stdout, _) = xvfb_run_output(&args, &[]);
    serde_json::from_str(stdout.lines().last().expect("JSON")).expect("valid JSON")
}

/// Each frame's passes, by name, in a `view --json`.
fn passes_per_frame(json: &serde_json::Value) -> Vec<Vec<String>> {
    json["frames"]
        .as_array()
        .expect("frames")
        .iter()
        .map(|f| {
            f["passes"]
                .as_array()
                .expect("passes")
                .iter()
                .map(|p| p["name"].as_str().unwrap_or_default().to_owned())
                .collect()
        })
        .collect()
}

/// A still view stops refining where its mean has converged (`accumulate::Convergence`, told
/// at the powers of two of its frames), before its limit of 64 frames: the frames up to there
/// accumulate, the next post-processes the mean once more, and the rest only tone-map it.
/// (This scene converges after 32 frames.)
#[test]
fn a_still_view_stops_where_its_mean_has_converged() {
    if !on_path("xvfb-run") {
        common::missing_input("xvfb-run (Debian packages xvfb and xauth; tools/setup.sh)");
        return;
    }
    let json = scripted_view("40", "16", &[]);
    let frames = passes_per_frame(&json);
    let has = |passes: &[String], name: &str| passes.iter().any(|p| p == name);
    assert_eq!(frames.len(), 40);
    let refined = frames.iter().take_while(|f| has(f, "accumulate")).count();
    assert!(
        refined.is_power_of_two() && (4..40).contains(&refined),
        "refined for {refined} frames"
    );
    assert!(
        frames[refined..]
            .iter()
            .all(|f| !has(f, "accumulate") && !has(f, "gbuffer")),
        "a converged mean is only shown"
    );
    assert!(
        frames[refined + 1..]
            .iter()
            .all(|f| !has(f, "glow_composite") && has(f, "tonemap")),
        "then only tone-mapped"
    );
    // The JSON says where and how it converged.
    let convergence = &json["convergence"];
    assert_eq!(convergence["frames"], refined, "{convergence}");
    assert_eq!(convergence["converged"], true, "{convergence}");
}

/// A still view refines itself: every frame blends into the running mean (`accumulate`), each
/// frame after the first brings a new light set (its shadow maps are rendered again), and once
/// the mean is finished a frame only tone-maps it; a view that turns every frame starts
/// the mean over and keeps its shadow maps.
#[test]
fn a_still_view_refines_and_a_moving_one_keeps_its_shadow_maps() {
    if !on_path("xvfb-run") {
        common::missing_input("xvfb-run (Debian packages xvfb and xauth; tools/setup.sh)");
        return;
    }
    let run = |extra: &[&str]| passes_per_frame(&scripted_view("3", "4", extra));
    let has = |passes: &[String], name: &str| passes.iter().any(|p| p == name);
    // Refined for 2 frames, then shown again: the third frame only post-processes the mean.
    let still = run(&["--accumulate", "2"]);
    assert!(still[..2].iter().all(|f| has(f, "accumulate")), "{still:?}");
    assert!(
        still[..2].iter().all(|f| has(f, "shadow_maps")),
        "new light sets: {still:?}"
    );
    assert!(
        !has(&still[2], "gbuffer")
            && !has(&still[2], "accumulate")
            && !has(&still[2], "glow_composite")
            && has(&still[2], "tonemap"),
        "a finished mean is only tone-mapped: {still:?}"
    );
    // Without refinement the frame's HDR image is still kept, post-processed: the next frames
    // only tone-map it (an exposure change costs no more).
    let kept = run(&["--accumulate", "1"]);
    assert!(
        has(&kept[0], "gbuffer") && has(&kept[0], "glow_composite"),
        "{kept:?}"
    );
    assert!(
        kept[1..]
            .iter()
            .all(|f| !has(f, "gbuffer") && !has(f, "glow_composite") && has(f, "tonemap")),
        "a still view without refinement is only tone-mapped again: {kept:?}"
    );
    let moving = run(&["--orbit", "5"]);
    assert!(has(&moving[0], "shadow_maps"), "{moving:?}");
    assert!(
        moving[1..].iter().all(|f| !has(f, "shadow_maps")),
        "camera moves keep the maps: {moving:?}"
    );
}

/// Edits a copy of the shaders while a window runs on it: a valid edit rebuilds the pipelines
/// that use the file, a broken one is reported with its file and line while the last good
/// pipelines keep running (the window goes on and quits cleanly). `$0` is the binary, `$1` the
/// copy.
const SHADER_EDITS_START: &str = r#"PROBELIGHT_SHADER_DIR="$1" timeout 120 "$0" view --width 64 --height 48 --lights 4 --shadow-res 256 --accumulate 1 & pid=$!"#;
const SHADER_EDITS: &str = r#"
sleep 1
echo '// an edit' >> "$1/tonemap.frag"
sleep 6
echo 'not glsl' >> "$1/tonemap.frag"
sleep 6
xdotool windowfocus --sync $wid key Escape
"#;

#[test]
fn saving_a_shader_rebuilds_the_pipelines_and_an_error_keeps_them() {
    let copy = common::temp_dir("view-shaders");
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let status = Command::new("cp")
        .arg("-r")
        .arg(format!("{}/.", source.display()))
        .arg(&copy)
        .status()
        .expect("run cp");
    assert!(status.success());
    let log = "warn,probelight::view=info";
    let Some(stderr) = drive_window(SHADER_EDITS_START, SHADER_EDITS, &copy, log) else {
        return;
    };
    // The comment changes tone mapping's SPIR-V (its debug info): its two pipelines alone.
    assert!(
        stderr.contains("shaders reloaded from") && stderr.contains(": 2 of "),
        "{stderr}"
    );
    assert!(
        stderr.contains("shader reload:") && stderr.contains("tonemap.frag:"),
        "the broken edit's error names the file: {stderr}"
    );
    assert!(stderr.contains(" frames, "), "no frame report: {stderr}");
}

/// R reloads the scene file in the running window: an edit is picked up; a broken file is
/// reported with its path and the view goes on with what it had (and quits cleanly). `$0` is
/// the binary, `$1` the scene file.
const SCENE_RELOAD_START: &str = r#"timeout 120 "$0" view "$1" --width 64 --height 48 --lights 4 --shadow-res 256 --accumulate 1 & pid=$!"#;
const SCENE_RELOAD: &str = r#"
sleep 2
sed -i 's/intensity = 1.0/intensity = 2.0/' "$1"
xdotool windowfocus --sync $wid key r
sleep 5
echo 'not_a_key = 1' >> "$1"
xdotool windowfocus --sync $wid key r
sleep 5
xdotool windowfocus --sync $wid key Escape
"#;

#[test]
fn r_reloads_the_scene_and_a_broken_file_keeps_the_old_one() {
    let assets = common::repo().join("assets");
    let dir = common::temp_dir("view-reload");
    let scene = common::write_scene(
        &dir,
        &format!(
            r#"
[environment]
path = "{}"
intensity = 1.0
[camera]
position = [0.0, 0.6, 1.6]
target = [0.0, 0.35, 0.0]
[[object]]
path = "{}"
"#,
            assets.join("studio.exr").display(),
            assets.join("spot.glb").display()
        ),
    );
    let log = "warn,probelight::view=info";
    let Some(stderr) = drive_window(SCENE_RELOAD_START, SCENE_RELOAD, &scene, log) else {
        return;
    };
    assert!(stderr.contains("scene loaded"), "{stderr}");
    assert!(
        stderr.contains("not_a_key") && stderr.contains("the view keeps its scene"),
        "the broken file's error: {stderr}"
    );
    assert!(stderr.contains(" frames, "), "no frame report: {stderr}");
}

/// O opens the overlay's file dialog in the current directory, showing only the files a view
/// can load: Esc closes it (and does not quit the view), Down and Enter pick the map, which
/// then replaces the environment. `$0` is the binary, `$1` the directory to run in.
const FILE_DIALOG_START: &str = r#"cd "$1" || exit 91
timeout 120 "$0" view --width 480 --height 360 --lights 4 --shadow-res 256 --accumulate 1 & pid=$!"#;
const FILE_DIALOG: &str = r#"
sleep 2
xdotool windowfocus --sync $wid key o
sleep 2
xdotool windowfocus --sync $wid key Escape
sleep 1
xdotool windowfocus --sync $wid key o
sleep 2
xdotool windowfocus --sync $wid key Down
sleep 1
xdotool windowfocus --sync $wid key Return
sleep 5
xdotool windowfocus --sync $wid key Escape
"#;

#[test]
fn o_opens_a_file_dialog_that_loads_the_picked_map() {
    let dir = common::temp_dir("view-file-dialog");
    std::fs::copy(
        common::repo().join("assets/studio.exr"),
        dir.join("sky.exr"),
    )
    .unwrap();
    std::fs::write(dir.join("notes.txt"), "not a map").unwrap();
    let log = "warn,probelight::view=info";
    let Some(stderr) = drive_window(FILE_DIALOG_START, FILE_DIALOG, &dir, log) else {
        return;
    };
    assert!(stderr.contains("scene loaded"), "{stderr}");
    assert!(stderr.contains(" frames, "), "no frame report: {stderr}");
}

/// An Xvfb server on a display it picks itself, stopped when dropped.
struct Xvfb {
    server: std::process::Child,
    display: String,
}

impl Xvfb {
    fn start() -> Xvfb {
        use std::io::BufRead;
        let mut server = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "640x480x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("start Xvfb");
        let mut line = String::new();
        let stdout = server.stdout.take().expect("Xvfb's stdout");
        std::io::BufReader::new(stdout)
            .read_line(&mut line)
            .expect("Xvfb's display number");
        Xvfb {
            server,
            display: format!(":{}", line.trim()),
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.server.kill();
        let _ = self.server.wait();
    }
}

/// A map dragged from another client onto the window and dropped (XDND, as a file manager
/// does) replaces the environment: winit turns the drop into the file's path, and the view
/// loads it as it loads R's and the file dialog's files.
#[test]
fn a_map_dropped_on_the_window_replaces_the_environment() {
    if !on_path("Xvfb") {
        common::missing_input("Xvfb (Debian package xvfb; tools/setup.sh)");
        return;
    }
    let _one_at_a_time = XVFB.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let xvfb = Xvfb::start();
    let dir = common::temp_dir("view-drop");
    // A space in the name: the URI carries it percent-encoded.
    let map = dir.join("dropped sky.exr");
    std::fs::copy(common::repo().join("assets/studio.exr"), &map).unwrap();
    let uri = format!("file://{}", map.display()).replace(' ', "%20");
    let log_path = dir.join("view.log");
    let mut view = validated(PROBELIGHT)
        .args(["view", "--width", "96", "--height", "64", "--lights", "4"])
        .args(["--shadow-res", "256", "--accumulate", "1"])
        .env("DISPLAY", &xvfb.display)
        .env("RUST_LOG", "warn,probelight::view=info")
        .stderr(std::fs::File::create(&log_path).unwrap())
        .spawn()
        .expect("start probelight view");
    let x = xdnd::Display::connect(&xvfb.display);
    let window = x.find_window("probelight", std::time::Duration::from_secs(60));
    let log = || std::fs::read_to_string(&log_path).unwrap_or_default();
    let Some(window) = window else {
        let _ = view.kill();
        panic!("no probelight window: {}", log());
    };
    let accepted = x.drop_uri(window, &uri);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !log().contains("scene loaded") && std::time::Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    x.close(window);
    let status = view.wait().expect("wait for probelight view");
    let log = log();
    assert!(accepted, "the window did not accept the drop: {log}");
    assert!(status.success(), "view failed ({status:?}): {log}");
    assert!(
        log.contains("scene loaded"),
        "the dropped map was not loaded: {log}"
    );
    assert!(
        !log.contains("vulkan validation"),
        "validation messages: {log}"
    );
}
