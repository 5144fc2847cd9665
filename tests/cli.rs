//! Every command-line path through the real binary, on tiny frames: `--trace`, `--json`,
//! `--dot`, `--stats`, `graph --json`, `compare`, `--device` (index, name, and a bad one),
//! `PROBELIGHT_SHADER_DIR` (also a broken shader), `bench --quick`, `bench --interactive`,
//! `bench --paper`, `bench --limits`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SMALL: [&str; 8] = [
    "--width",
    "24",
    "--height",
    "16",
    "--lights",
    "4",
    "--shadow-res",
    "256",
];

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("probelight-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn probelight(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_probelight"))
        .args(args)
        .env("PROBELIGHT_VALIDATION", "1")
        .env("LP_NUM_THREADS", "2")
        .output()
        .expect("run probelight")
}

/// Runs `probelight ARGS`, which must succeed without a validation message; returns stdout.
fn succeeds(args: &[&str]) -> String {
    let output = probelight(args);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{args:?} failed: {stderr}");
    assert!(!stderr.contains("validation"), "{args:?}: {stderr}");
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `--trace t.png` draws the trace's timeline instead: a PNG with a row for the GPU queue and
/// one for the CPU, whose pixels are not all the background.
#[test]
fn render_draws_its_trace_as_a_picture() {
    let dir = temp_dir("trace-png");
    let (out, trace) = (dir.join("x.exr"), dir.join("t.png"));
    succeeds(
        &[
            &["render", "--out", path(&out), "--trace", path(&trace)][..],
            &SMALL,
        ]
        .concat(),
    );
    let picture = image::open(&trace).expect("a PNG").to_rgb8();
    assert_eq!(picture.dimensions(), (1200, 260));
    let coloured = picture
        .pixels()
        .filter(|p| p.0.iter().max().unwrap() - p.0.iter().min().unwrap() > 40)
        .count();
    assert!(
        coloured > 10_000,
        "{coloured} coloured pixels: no bars drawn"
    );
}

#[test]
fn render_writes_its_trace_dot_and_json() {
    let dir = temp_dir("render");
    let (out, trace, dot) = (dir.join("x.exr"), dir.join("t.json"), dir.join("f.dot"));
    let stdout = succeeds(
        &[
            &[
                "render",
                "--accumulate",
                "1",
                "--out",
                path(&out),
                "--trace",
                path(&trace),
                "--dot",
                path(&dot),
            ][..],
            &SMALL,
            &["--json"],
        ]
        .concat(),
    );
    let json: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("JSON line")).expect("JSON");
    for key in ["wall_ms", "gpu_ms", "lights", "passes", "memory", "device"] {
        assert!(!json[key].is_null(), "--json lacks {key}: {json}");
    }
    assert!(json["memory"]["aliased_bytes"].as_u64().is_some(), "{json}");
    // Which device made the numbers: its name, kind and driver.
    for key in ["name", "kind", "api_version", "driver"] {
        assert!(
            json["device"][key].is_string(),
            "--json's device lacks {key}: {json}"
        );
    }
    let trace: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&trace).unwrap()).expect("trace JSON");
    let events = trace["traceEvents"].as_array().expect("traceEvents");
    assert_eq!(trace["otherData"]["device"], json["device"], "{trace}");
    assert!(trace["otherData"]["gpu_clock"].is_string(), "{trace}");
    // Every executed pass once on the GPU track, for as long as its timestamps say, and no
    // two passes of the one queue overlap.
    let mut gpu: Vec<(f64, f64, &str)> = events
        .iter()
        .filter(|e| e["cat"] == "gpu")
        .map(|e| {
            (
                e["ts"].as_f64().unwrap(),
                e["dur"].as_f64().unwrap(),
                e["name"].as_str().unwrap(),
            )
        })
        .collect();
    let passes = json["passes"].as_array().unwrap();
    assert_eq!(gpu.len(), passes.len(), "{trace}");
    for pass in passes {
        let name = pass["name"].as_str().unwrap();
        let on_track: Vec<_> = gpu.iter().filter(|e| e.2 == name).collect();
        assert_eq!(on_track.len(), 1, "{name}: {trace}");
        let ms = pass["gpu_ms"].as_f64().unwrap();
        assert!(
            (on_track[0].1 - ms * 1e3).abs() <= 1e-6 * ms * 1e3 + 1e-9,
            "{name}: {trace}"
        );
    }
    gpu.sort_by(|a, b| a.0.total_cmp(&b.0));
    for pair in gpu.windows(2) {
        assert!(
            pair[0].0 + pair[0].1 <= pair[1].0 + 1e-3,
            "{pair:?} overlap"
        );
    }
    // The CPU track: the frame's phases, each once, the GPU work within the frame.
    let cpu: Vec<&str> = events
        .iter()
        .filter(|e| e["cat"] == "cpu")
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    for phase in [
        "scene, map and lights",
        "device and pipelines",
        "upload",
        "declare",
        "compile",
        "record",
        "submit and wait",
        "readback",
    ] {
        assert_eq!(
            cpu.iter().filter(|&&n| n == phase).count(),
            1,
            "{phase}: {trace}"
        );
    }
    assert!(
        events
            .iter()
            .any(|e| e["ph"] == "i" && e["name"] == "frame 0"),
        "{trace}"
    );
    let dot = std::fs::read_to_string(&dot).unwrap();
    assert!(
        dot.starts_with("digraph") && dot.contains("gbuffer"),
        "{dot}"
    );
    assert!(out.is_file());
}

/// A plain `render` is a mean of frames until it has converged (`accumulate::RENDER_FRAMES`,
/// at a power of two of frames): the JSON says how many and its convergence estimate, the
/// trace shows every frame, each with every pass once (for as long as the frame's timestamps
/// say), and the JSON's pass times are the sums over the frames.
#[test]
fn an_accumulated_render_traces_every_frame() {
    let dir = temp_dir("render-accumulated");
    let (out, trace) = (dir.join("x.exr"), dir.join("t.json"));
    let stdout = succeeds(
        &[
            &["render", "--out", path(&out), "--trace", path(&trace)][..],
            &SMALL,
            &["--json"],
        ]
        .concat(),
    );
    let json: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let frames = json["accumulate"].as_u64().unwrap() as u32;
    let at_most = probelight::accumulate::RENDER_FRAMES.at_most();
    assert!(
        frames.is_power_of_two() && (4..=at_most).contains(&frames),
        "{json}"
    );
    let convergence = &json["convergence"];
    assert_eq!(convergence["frames"], frames, "{json}");
    let converged = convergence["relmse_against_half"].as_f64().unwrap()
        < probelight::accumulate::CONVERGED_RELMSE;
    assert_eq!(convergence["converged"], converged, "{json}");
    assert!(converged || frames == at_most, "{json}");
    let trace: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&trace).unwrap()).expect("trace JSON");
    let events = trace["traceEvents"].as_array().expect("traceEvents");
    let markers = events.iter().filter(|e| e["ph"] == "i").count();
    assert_eq!(markers, frames as usize, "one marker per frame: {trace}");
    let mut gpu: Vec<(f64, f64)> = Vec::new();
    for pass in json["passes"].as_array().unwrap() {
        let name = pass["name"].as_str().unwrap();
        let on_track: Vec<_> = events
            .iter()
            .filter(|e| e["cat"] == "gpu" && e["name"] == name)
            .map(|e| (e["ts"].as_f64().unwrap(), e["dur"].as_f64().unwrap()))
            .collect();
        // Once per frame, the outline's coverage in the first frames only (`COVERED_FRAMES`).
        assert!(
            (1..=frames as usize).contains(&on_track.len()),
            "{name}: {} times",
            on_track.len()
        );
        let traced_ms: f64 = on_track.iter().map(|e| e.1 * 1e-3).sum();
        let ms = pass["gpu_ms"].as_f64().unwrap();
        assert!(
            (traced_ms - ms).abs() <= 1e-6 * ms + 1e-9,
            "{name}: {traced_ms} against {ms}"
        );
        gpu.extend(on_track);
    }
    let gbuffer = events.iter().filter(|e| e["name"] == "gbuffer").count();
    assert_eq!(gbuffer, frames as usize, "{trace}");
    gpu.sort_by(|a, b| a.0.total_cmp(&b.0));
    for pair in gpu.windows(2) {
        assert!(
            pair[0].0 + pair[0].1 <= pair[1].0 + 1e-3,
            "{pair:?} overlap"
        );
    }
    assert!(out.is_file());
}

/// `--stats`: each pass's pipeline statistics in the JSON, the trace and the DOT (lavapipe has
/// the queries); without it, the JSON says they were not asked for.
#[test]
fn render_stats_counts_each_pass() {
    let dir = temp_dir("stats");
    let (out, trace, dot) = (dir.join("x.png"), dir.join("t.json"), dir.join("f.dot"));
    let args = [
        &[
            "render",
            "--stats",
            "--json",
            "--out",
            path(&out),
            "--trace",
            path(&trace),
        ][..],
        // Every triangle: at 24 x 16 the G-buffer would draw a simplified copy of the spot.
        &["--dot", path(&dot), "--no-geometry-lod"],
        &SMALL,
    ]
    .concat();
    let stdout = succeeds(&args);
    let json: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert!(
        json["stats"].as_str().unwrap().starts_with("counted"),
        "{json}"
    );
    let pass = |name: &str| {
        json["passes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap_or_else(|| panic!("no pass {name}: {json}"))
            .clone()
    };
    let gbuffer = pass("gbuffer");
    // spot.glb's triangles, each drawn once; every pixel of 24 x 16 covered at most a few times.
    let primitives = gbuffer["stats"]["input_assembly_primitives"]
        .as_u64()
        .unwrap();
    assert!(primitives > 5000, "{gbuffer}");
    assert!(
        gbuffer["stats"]["vertex_shader_invocations"]
            .as_u64()
            .unwrap()
            > 0,
        "{gbuffer}"
    );
    let fragments = gbuffer["stats"]["fragment_shader_invocations"]
        .as_u64()
        .unwrap();
    assert!(fragments > 0 && fragments < 24 * 16 * 16, "{gbuffer}");
    // A fullscreen pass is one triangle.
    assert_eq!(
        pass("tonemap")["stats"]["input_assembly_primitives"],
        1,
        "{json}"
    );
    let trace: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&trace).unwrap()).unwrap();
    let traced = trace["traceEvents"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "gbuffer")
        .unwrap();
    assert_eq!(traced["args"]["stats"], gbuffer["stats"], "{trace}");
    assert!(std::fs::read_to_string(&dot)
        .unwrap()
        .contains("primitives"));

    let plain = succeeds(&[&["render", "--json", "--out", path(&out)][..], &SMALL].concat());
    let json: serde_json::Value = serde_json::from_str(plain.lines().last().unwrap()).unwrap();
    assert!(
        json["stats"].as_str().unwrap().starts_with("not asked"),
        "{json}"
    );
    assert!(json["passes"][0]["stats"].is_null(), "{json}");
}

/// Outside RenderDoc, `--renderdoc-capture` renders as usual and says why nothing was captured.
#[test]
fn renderdoc_capture_outside_renderdoc_warns_and_renders() {
    let dir = temp_dir("renderdoc");
    let out = dir.join("x.png");
    let output = probelight(
        &[
            &["render", "--renderdoc-capture", "--out", path(&out)][..],
            &SMALL,
        ]
        .concat(),
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(
        stderr.contains("--renderdoc-capture: not running under RenderDoc"),
        "{stderr}"
    );
    assert!(out.is_file());
}

#[test]
fn graph_and_compare() {
    let stdout = succeeds(&[&["graph", "--json"][..], &SMALL].concat());
    let plan: serde_json::Value = serde_json::from_str(&stdout).expect("plan JSON");
    assert!(
        plan["memory"]["unaliased_bytes"].as_u64().is_some(),
        "{plan}"
    );
    let dir = temp_dir("compare");
    let out = dir.join("x.exr");
    succeeds(&[&["render", "--out", path(&out)][..], &SMALL].concat());
    let compared = succeeds(&["compare", path(&out), path(&out)]);
    assert!(compared.contains("relMSE 0.000000"), "{compared}");
    // Where the error of a coarser render sits, as a picture of the render's size.
    let coarse = dir.join("coarse.exr");
    succeeds(
        &[
            &["render", "--method", "uniform", "--out", path(&coarse)][..],
            &SMALL,
        ]
        .concat(),
    );
    let map = dir.join("error.png");
    let compared = succeeds(&[
        "compare",
        path(&coarse),
        path(&out),
        "--error-map",
        path(&map),
    ]);
    assert!(compared.contains("worst 1% of pixels: "), "{compared}");
    let picture = image::open(&map).expect("error map PNG").to_rgba8();
    let rendered = probelight::metrics::read_exr(&out).unwrap();
    assert_eq!(
        (picture.width() as usize, picture.height() as usize),
        (rendered.width, rendered.height)
    );
    assert!(
        picture.pixels().any(|p| p[0] > 0 || p[2] > 0),
        "the grid differs from median cut somewhere"
    );
    // A map that is not a PNG: one line naming it, nothing written.
    let jpeg = dir.join("error.jpg");
    let output = probelight(&[
        "compare",
        path(&coarse),
        path(&out),
        "--error-map",
        path(&jpeg),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success() && stderr.trim().lines().count() == 1,
        "{stderr}"
    );
    assert!(stderr.contains("error.jpg"), "{stderr}");
    assert!(!jpeg.exists());
}

#[test]
fn devices_by_index_and_name_and_a_bad_one() {
    let dir = temp_dir("device");
    let out = dir.join("x.png");
    succeeds(
        &[
            &["--device", "0", "render", "--out", path(&out)][..],
            &SMALL,
        ]
        .concat(),
    );
    succeeds(
        &[
            &["--device", "llvmpipe", "render", "--out", path(&out)][..],
            &SMALL,
        ]
        .concat(),
    );
    let bad = dir.join("bad.png");
    let output = probelight(
        &[
            &["--device", "no-such-gpu", "render", "--out", path(&bad)][..],
            &SMALL,
        ]
        .concat(),
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("no-such-gpu") && stderr.lines().count() == 1,
        "{stderr}"
    );
    assert!(!bad.exists());
}

/// A small validated `render --out out` whose shaders are compiled from `shaders` at run time.
fn render_with_shaders(shaders: &Path, out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_probelight"))
        .args([&["render", "--out", path(out)][..], &SMALL].concat())
        .env("PROBELIGHT_VALIDATION", "1")
        .env("LP_NUM_THREADS", "2")
        .env("PROBELIGHT_SHADER_DIR", shaders)
        .output()
        .unwrap()
}

#[test]
fn shaders_compiled_from_disk_give_the_same_image() {
    let dir = temp_dir("shader-dir");
    let (built_in, from_disk) = (dir.join("a.exr"), dir.join("b.exr"));
    succeeds(&[&["render", "--out", path(&built_in)][..], &SMALL].concat());
    let shaders = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let output = render_with_shaders(&shaders, &from_disk);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let compared = succeeds(&["compare", path(&from_disk), path(&built_in)]);
    assert!(compared.contains("relMSE 0.000000"), "{compared}");
}

#[test]
fn bench_quick_writes_its_csv() {
    let dir = temp_dir("bench");
    let csv = dir.join("bench.csv");
    succeeds(&["bench", "--quick", "--csv", path(&csv)]);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.lines().count() > 2, "{text}");
}

/// `bench --limits --quick`: the widest map the device holds lights the built-in scene (the
/// command fails on a non-finite image; the full run adds the largest map the loader accepts:
/// a benchmark, minutes). One row, every column filled.
#[test]
fn bench_limits_renders_the_widest_map() {
    let stdout = succeeds(&["bench", "--limits", "--quick"]);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    let header: Vec<&str> = lines[0].split(',').collect();
    let row: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(row.len(), header.len(), "{stdout}");
    assert_eq!((row[0], row[2]), ("widest map", "8"), "{stdout}");
    assert!(
        row[3..].iter().all(|v| v.parse::<f64>().is_ok()),
        "{stdout}"
    );
}

/// `bench --interactive` times a full frame, a camera-only frame and an exposure-only frame
/// through the window's caches; it checks each frame's passes itself, and the cheaper kinds
/// cost less than the full frame.
#[test]
fn bench_interactive_reports_the_three_kinds_of_frame() {
    let dir = temp_dir("interactive");
    let csv = dir.join("interactive.csv");
    let args = [
        &[
            "bench",
            "--interactive",
            "--frames",
            "1",
            "--csv",
            path(&csv),
        ][..],
        &SMALL,
    ]
    .concat();
    succeeds(&args);
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let names: Vec<&str> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(names, ["full", "camera", "exposure"], "{text}");
    let gpu_ratio = |row: &[&str]| row[3].parse::<f64>().unwrap();
    assert_eq!(gpu_ratio(&rows[0]), 1.0, "{text}");
    // Not a timing test: a post-only frame runs a handful of tiny passes against dozens.
    assert!(gpu_ratio(&rows[2]) < 1.0, "{text}");
}

/// `bench --paper` on a tiny configuration: every row in both configurations, the device in
/// the JSON, and a Markdown table with one line per row pair.
#[test]
fn bench_paper_has_both_configurations_for_every_row() {
    let dir = temp_dir("paper");
    let summary = dir.join("paper.md");
    let stdout = succeeds(&[
        "bench",
        "--paper",
        "--sweep-models",
        "assets/spot.glb",
        "--sweep-size",
        "32x24",
        "--sweep-ssaa",
        "1,2",
        "--frames",
        "1",
        "--shadow-res",
        "256",
        "--json",
        "--summary",
        path(&summary),
    ]);
    let json: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    assert!(
        json["device"]["name"]
            .as_str()
            .is_some_and(|n| !n.is_empty()),
        "{json}"
    );
    assert!(json["device"]["api_version"].as_str().is_some(), "{json}");
    let rows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4, "{json}");
    for ssaa in [1, 2] {
        let configs: Vec<&str> = rows
            .iter()
            .filter(|r| r["ssaa"] == ssaa)
            .map(|r| r["config"].as_str().unwrap())
            .collect();
        assert_eq!(configs, ["paper", "default"], "{json}");
    }
    for row in rows {
        assert_eq!(
            (row["width"].as_u64(), row["height"].as_u64()),
            (Some(32), Some(24))
        );
        assert_eq!(row["model"], "spot");
        assert!(row["triangles"].as_u64().unwrap() > 5000, "{row}");
        let (min, median, max) = (
            row["min_ms"].as_f64(),
            row["median_ms"].as_f64(),
            row["max_ms"].as_f64(),
        );
        assert!(min <= median && median <= max && min > Some(0.0), "{row}");
        let passes = row["passes"].as_object().unwrap();
        assert!(
            passes.contains_key("gbuffer") && passes.contains_key("tonemap"),
            "{row}"
        );
        // The paper's configuration: 4 lights per pass, so several light batches.
        let batches = passes
            .keys()
            .filter(|k| {
                k.strip_prefix("light_batch_")
                    .is_some_and(|i| i.parse::<u32>().is_ok())
            })
            .count();
        if row["config"] == "paper" {
            assert!(batches > 1, "{row}");
        } else {
            assert_eq!(batches, 1, "{row}");
        }
    }
    let table = std::fs::read_to_string(&summary).unwrap();
    assert_eq!(
        table.lines().filter(|l| l.starts_with("| spot")).count(),
        2,
        "{table}"
    );
    assert!(table.starts_with("Device: "), "{table}");
}

#[test]
fn bench_paper_without_its_models_names_the_missing_file() {
    let output = probelight(&["bench", "--paper", "--sweep-models", "no/such/model.glb"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("no/such/model.glb: model not found"),
        "{stderr}"
    );
    let output = probelight(&["bench", "--paper", "--sweep-size", "800"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("--sweep-size") && stderr.contains("WIDTHxHEIGHT"),
        "{stderr}"
    );
}

/// A shader that does not compile (from `PROBELIGHT_SHADER_DIR`) fails the start with its
/// file and line, writes no output, and leaves nothing behind: every pipeline built before it
/// is destroyed (the validation layer would report a leaked object at device destruction).
#[test]
fn a_broken_shader_fails_with_its_line_and_leaks_nothing() {
    let dir = temp_dir("broken-shader");
    let shaders = dir.join("shaders");
    std::fs::create_dir_all(shaders.join("include")).unwrap();
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    for sub in ["", "include"] {
        for entry in std::fs::read_dir(source.join(sub)).unwrap() {
            let entry = entry.unwrap();
            if entry.file_type().unwrap().is_file() {
                std::fs::copy(entry.path(), shaders.join(sub).join(entry.file_name())).unwrap();
            }
        }
    }
    // The last pipeline the renderer builds: all the others exist when it fails.
    let tonemap = shaders.join("tonemap.frag");
    let text = std::fs::read_to_string(&tonemap).unwrap();
    std::fs::write(&tonemap, format!("{text}\nthis is not glsl;\n")).unwrap();
    let out = dir.join("out.png");
    let output = render_with_shaders(&shaders, &out);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(stderr.contains("tonemap.frag:"), "{stderr}");
    assert!(!stderr.to_lowercase().contains("validation"), "{stderr}");
    assert!(!out.exists());
}

/// `render --debug-view NAME` writes a G-buffer target or a shadow map as a PNG (validation
/// on): each differs from the shaded image and from the others; an .exr output, an unknown
/// name and a bad map index are one-line errors that write nothing.
#[test]
fn debug_views_render_each_target() {
    let dir = temp_dir("debug-views");
    let small = [
        "--width",
        "48",
        "--height",
        "32",
        "--lights",
        "4",
        "--shadow-res",
        "256",
    ];
    let render = |extra: &[&str], out: &Path| {
        let out = out.to_str().unwrap().to_owned();
        let mut args = vec!["render", "--out", out.as_str()];
        args.extend_from_slice(&small);
        args.extend_from_slice(extra);
        probelight(&args)
    };
    let shaded_path = dir.join("shaded.png");
    assert!(render(&[], &shaded_path).status.success());
    let mut images = vec![image::open(&shaded_path).unwrap().to_rgba8()];
    for view in [
        "depth",
        "normal",
        "facet-normal",
        "base-colour",
        "roughness-metallic",
        "reflection",
        "shadow-map:0",
        "glow-level:2",
    ] {
        let out = dir.join(format!("{view}.png").replace(':', "-"));
        let output = render(&["--debug-view", view], &out);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(output.status.success(), "{view}: {stderr}");
        assert!(!stderr.contains("validation"), "{view}: {stderr}");
        let image = image::open(&out).unwrap().to_rgba8();
        assert_eq!((image.width(), image.height()), (48, 32));
        assert!(
            images.iter().all(|other| *other != image),
            "{view} looks like an earlier view"
        );
        images.push(image);
    }
    for (args, message) in [
        (
            &["--debug-view", "normal"][..],
            "--debug-view writes a .png",
        ),
        (&["--debug-view", "albedo"], "unknown debug view 'albedo'"),
        (
            &["--debug-view", "shadow-map:x"],
            "'x' is not a shadow-map index",
        ),
        (&["--debug-view", "glow-level:9"], "'9' is not a glow level"),
    ] {
        let out = dir.join("refused.exr");
        let output = render(args, &out);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{args:?}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert!(!out.exists());
    }
}

/// `render --json` says how many triangles the G-buffer drew: at 24 x 16 a simplified copy of
/// the spot (`probelight::scene::lod`), with `--no-geometry-lod` every triangle of the scene.
#[test]
fn render_json_counts_the_gbuffer_triangles() {
    let dir = temp_dir("gbuffer-triangles");
    let out = dir.join("x.png");
    let counts = |extra: &[&str]| {
        let args = [
            &["render", "--json", "--out", path(&out)][..],
            extra,
            &SMALL,
        ]
        .concat();
        let stdout = succeeds(&args);
        let json: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
        let count = |key: &str| {
            json[key]
                .as_u64()
                .unwrap_or_else(|| panic!("{key}: {json}"))
        };
        (count("triangles"), count("gbuffer_triangles"))
    };
    let (scene, simplified) = counts(&[]);
    assert!(
        simplified < scene,
        "{simplified} of {scene} triangles drawn"
    );
    assert_eq!(counts(&["--no-geometry-lod"]), (scene, scene));
}
