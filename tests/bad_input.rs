//! Bad input through the real binary: a non-zero exit, one line on stderr that names the file,
//! no panic, and no output file.

use std::path::{Path, PathBuf};
use std::process::Command;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "probelight-bad-input-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `probelight ARGS` and checks the failure contract; returns stderr.
fn fails(args: &[&str], names: &str, out: &Path) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_probelight"))
        .args(args)
        .env("PROBELIGHT_VALIDATION", "1")
        .output()
        .expect("run probelight");
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(
        !output.status.success(),
        "{args:?} succeeded; stderr: {stderr}"
    );
    assert_eq!(
        output.status.code(),
        Some(1),
        "{args:?}: exit status {:?} (a crash?); stderr: {stderr}",
        output.status
    );
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    let lines: Vec<_> = stderr
        .lines()
        .filter(|l| l.starts_with("probelight:"))
        .collect();
    assert_eq!(
        lines.len(),
        1,
        "{args:?}: expected one error line, got: {stderr}"
    );
    assert!(
        lines[0].contains(names),
        "{args:?}: the error does not name '{names}': {stderr}"
    );
    // A cause printed inside its outer message is not printed again after it.
    let parts: Vec<_> = lines[0].split(": ").collect();
    assert!(
        parts.windows(2).all(|w| w[0] != w[1]),
        "{args:?}: the error repeats a cause: {}",
        lines[0]
    );
    assert!(
        !out.exists(),
        "{args:?} left an output file {}",
        out.display()
    );
    stderr
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn repo_asset(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn missing_scene_file() {
    let dir = temp_dir("missing-scene");
    let out = dir.join("x.png");
    fails(
        &["render", "nope.toml", "--out", out.to_str().unwrap()],
        "nope.toml",
        &out,
    );
}

#[test]
fn scene_with_unknown_key() {
    let dir = temp_dir("unknown-key");
    let scene = write(&dir, "typo.toml", b"[render]\nwidht = 64\n");
    let out = dir.join("x.exr");
    let err = fails(
        &[
            "render",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        "typo.toml",
        &out,
    );
    assert!(
        err.contains("widht"),
        "the error names the unknown key: {err}"
    );
}

#[test]
fn scene_with_syntax_error() {
    let dir = temp_dir("syntax");
    let scene = write(&dir, "broken.toml", b"[render\nwidth = ");
    let out = dir.join("x.png");
    fails(
        &[
            "render",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        "broken.toml",
        &out,
    );
}

#[test]
fn missing_environment_map() {
    let dir = temp_dir("missing-env");
    let out = dir.join("x.png");
    fails(
        &[
            "render",
            "--env",
            "/nonexistent/sky.exr",
            "--out",
            out.to_str().unwrap(),
        ],
        "sky.exr",
        &out,
    );
}

#[test]
fn truncated_exr_map() {
    let dir = temp_dir("truncated-exr");
    let bytes = std::fs::read(repo_asset("studio.exr")).unwrap();
    let map = write(&dir, "cut.exr", &bytes[..bytes.len() / 3]);
    let out = dir.join("x.png");
    fails(
        &[
            "render",
            "--env",
            map.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        "cut.exr",
        &out,
    );
}

#[test]
fn garbage_hdr_map() {
    let dir = temp_dir("garbage-hdr");
    let map = write(
        &dir,
        "noise.hdr",
        b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 99999999 +X 99999999\n\x01\x02",
    );
    let out = dir.join("x.png");
    fails(
        &[
            "render",
            "--env",
            map.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        "noise.hdr",
        &out,
    );
}

#[test]
fn truncated_glb_model() {
    let dir = temp_dir("truncated-glb");
    let bytes = std::fs::read(repo_asset("spot.glb")).unwrap();
    let model = write(&dir, "half.glb", &bytes[..bytes.len() / 2]);
    let out = dir.join("x.png");
    fails(
        &[
            "render",
            "--model",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        "half.glb",
        &out,
    );
}

#[test]
fn garbage_model() {
    let dir = temp_dir("garbage-model");
    let model = write(&dir, "junk.gltf", b"{ not json");
    let out = dir.join("x.png");
    fails(
        &[
            "render",
            "--model",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        "junk.gltf",
        &out,
    );
}

#[test]
fn unsupported_output_format() {
    let dir = temp_dir("bad-out");
    let out = dir.join("x.bmp");
    fails(&["render", "--out", out.to_str().unwrap()], "x.bmp", &out);
}

#[test]
fn lights_of_a_missing_map() {
    let dir = temp_dir("lights-missing");
    let out = dir.join("plot.png");
    fails(
        &[
            "lights",
            "--env",
            "/nonexistent/map.hdr",
            "--plot",
            out.to_str().unwrap(),
        ],
        "map.hdr",
        &out,
    );
}

#[test]
fn bad_values_of_the_speed_options() {
    let dir = temp_dir("speed-options");
    let out = dir.join("x.png");
    let out_arg = out.to_str().unwrap();
    fails(
        &["render", "--shadow-maps", "0", "--out", out_arg],
        "--shadow-maps",
        &out,
    );
    fails(
        &["render", "--accumulate", "0", "--out", out_arg],
        "--accumulate",
        &out,
    );
    fails(
        &["render", "--ssaa-shading", "some", "--out", out_arg],
        "--ssaa-shading",
        &out,
    );
    fails(
        &["render", "--shadow-filter", "vsm", "--out", out_arg],
        "--shadow-filter",
        &out,
    );
    for strength in ["-0.5", "nan", "2"] {
        fails(
            &["render", "--vignette", strength, "--out", out_arg],
            "--vignette",
            &out,
        );
    }
    for bias in ["-1", "nan", "17"] {
        fails(
            &["render", "--shadow-bias", bias, "--out", out_arg],
            "--shadow-bias",
            &out,
        );
    }
    // The accuracy bench compares with the references at their own size.
    let csv = dir.join("sweep.csv");
    fails(
        &[
            "bench",
            "--accuracy",
            "--quick",
            "--width",
            "64",
            "--csv",
            csv.to_str().unwrap(),
        ],
        "--width",
        &csv,
    );
    fails(
        &[
            "bench",
            "--accuracy",
            "--quick",
            "--env",
            "map.hdr",
            "--csv",
            csv.to_str().unwrap(),
        ],
        "--env",
        &csv,
    );
    let scene = write(&dir, "coverage.toml", b"[render]\ncoverage = \"yes\"\n");
    let err = fails(
        &["render", scene.to_str().unwrap(), "--out", out_arg],
        "coverage.toml",
        &out,
    );
    assert!(err.contains("coverage"), "the error names the key: {err}");
    let scene = write(&dir, "bias.toml", b"[render]\nshadow_bias = -0.5\n");
    let err = fails(
        &["render", scene.to_str().unwrap(), "--out", out_arg],
        "bias.toml",
        &out,
    );
    assert!(
        err.contains("render.shadow_bias"),
        "the error names the key: {err}"
    );
}

#[test]
fn bad_time_and_error_targets() {
    let dir = temp_dir("targets");
    let out = dir.join("x.png");
    let out_arg = out.to_str().unwrap();
    fails(
        &["render", "--budget-ms", "0", "--out", out_arg],
        "--budget-ms",
        &out,
    );
    fails(
        &["render", "--target-error", "-1", "--out", out_arg],
        "--target-error",
        &out,
    );
    let missing = dir.join("none.json");
    fails(
        &[
            "render",
            "--budget-ms",
            "100",
            "--calibration",
            missing.to_str().unwrap(),
            "--out",
            out_arg,
        ],
        "none.json",
        &out,
    );
    let garbage = write(&dir, "garbage.json", b"{\"device\": 3}");
    fails(
        &[
            "render",
            "--target-error",
            "0.01",
            "--calibration",
            garbage.to_str().unwrap(),
            "--out",
            out_arg,
        ],
        "garbage.json",
        &out,
    );
    // A calibration of the first time model (five coefficients, no version).
    let old = write(
        &dir,
        "old-model.json",
        br#"{"device": "d", "time_coefficients": [1, 0, 0, 0, 0],
             "time_median_relative_error": 0.1, "time_worst_relative_error": 0.2,
             "configs": [{"config": {"lights": 16, "shadow_maps": 8, "shadow_res": 256,
                                     "ssaa": 1}, "median_rel_mse": 0.01, "worst_rel_mse": 0.02}]}"#,
    );
    fails(
        &[
            "render",
            "--budget-ms",
            "100",
            "--calibration",
            old.to_str().unwrap(),
            "--out",
            out_arg,
        ],
        "old-model.json",
        &out,
    );
}

/// A frame too large for the device's memory (16384^2 samples: 8 GiB of transient images on
/// lavapipe's 2 GiB heap) ends with one line that says how much, the largest image and the
/// settings to lower; no crash, no validation message, no output file. (On lavapipe: a GPU
/// may have the memory.)
#[test]
fn a_frame_larger_than_device_memory_names_the_settings() {
    let dir = temp_dir("out-of-memory");
    let out = dir.join("x.png");
    let err = fails(
        &[
            "render",
            "--device",
            "llvmpipe",
            "--width",
            "4096",
            "--height",
            "4096",
            "--ssaa",
            "4",
            "--lights",
            "4",
            "--out",
            out.to_str().unwrap(),
        ],
        "transient images",
        &out,
    );
    assert!(
        err.contains("--ssaa") && err.contains("16384x16384"),
        "{err}"
    );
    assert!(!err.contains("alidation"), "{err}");
}

/// Files on which the exr crate panics (found by `probelight fuzz`, kept in tests/fuzz/exr), one
/// whose channel name holds a line break, and one of 476 bytes whose header claims 8388594 x 8
/// texels (the decoder took 7 s to fail on it; it is now refused from its header, before any
/// decoding): one line naming the file, no panic message.
#[test]
fn exr_files_that_break_the_decoder_end_in_one_line() {
    let dir = temp_dir("fuzzed-exr");
    let out = dir.join("x.png");
    let kept = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz/exr");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&kept)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 2, "{}", kept.display());
    for file in files {
        let name = file.file_name().unwrap().to_str().unwrap().to_owned();
        let err = fails(
            &[
                "render",
                "--env",
                file.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            &name,
            &out,
        );
        if name.ends_with("-slow.exr") {
            assert!(err.contains("too few for that size"), "{err}");
        } else {
            assert!(err.contains("not a readable OpenEXR file"), "{err}");
        }
    }
}
