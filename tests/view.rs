//! `probelight view` through the real binary: a few frames in a window on a virtual X display
//! (Xvfb) with the validation layer on, and a clean one-line failure without a display.

use std::path::Path;
use std::process::{Command, Output};

const PROBELIGHT: &str = env!("CARGO_BIN_EXE_probelight");

/// `program` with the validation layer on and llvmpipe on two threads (as the other GPU tests).
fn validated(program: &str) -> Command {
    let mut command = Command::new(program);
    command
        .env("PROBELIGHT_VALIDATION", "1")
        .env("LP_NUM_THREADS", "2");
    command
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

/// Renders `--frames 3` under `xvfb-run -a` with `args` and checks that it succeeded cleanly.
fn three_frames(args: &[&str]) {
    let output = validated("xvfb-run")
        .args([
            "-a",
            "-s",
            "-screen 0 640x480x24",
            PROBELIGHT,
            "view",
            "--frames",
            "3",
        ])
        .args(args)
        .output()
        .expect("run xvfb-run");
    let stderr = stderr_of(&output);
    assert!(
        output.status.success(),
        "view {args:?} failed ({:?}): {stderr}",
        output.status
    );
    assert!(
        !stderr.contains("panicked"),
        "view {args:?} panicked: {stderr}"
    );
    assert!(
        !stderr.contains("vulkan validation"),
        "view {args:?}: validation messages: {stderr}"
    );
    assert!(
        stderr.contains("view: 3 frames"),
        "view {args:?} did not report its frames: {stderr}"
    );
}

#[test]
fn three_frames_in_a_virtual_window() {
    if !on_path("xvfb-run") {
        eprintln!("skipped: xvfb-run is not installed (Debian packages xvfb and xauth)");
        return;
    }
    // One after the other: two `xvfb-run -a` started at once can pick the same display.
    three_frames(&[
        "--width",
        "96",
        "--height",
        "64",
        "--lights",
        "8",
        "--shadow-res",
        "256",
    ]);
    three_frames(&[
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
    ]);
}
