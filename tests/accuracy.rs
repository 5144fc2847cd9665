//! Accuracy against the Mitsuba 3 ground truth of `tests/reference/`: every reference scene,
//! rendered with median cut and N = 256 lights (the scene's other settings as in its file),
//! stays below its relMSE threshold.
//!
//! The thresholds are measurements (one table, [`MEASURED`]) times a stated margin
//! ([`MARGIN`]); they are never loosened to let a change pass. A change that raises an error
//! re-measures (`cargo test --test accuracy -- --nocapture` prints every error) and says why in
//! its commit. Scenes whose maps or models are absent (`../shared/assets`) are skipped, saying
//! so (under CI they fail); `tools/accuracy_report.md` has the errors of other light counts and methods.

mod common;

use std::path::{Path, PathBuf};

use probelight::job::{Job, Overrides};
use probelight::metrics::{read_exr, rel_mse};
use probelight::scene::{SceneFile, BUILTIN_PREFIX};

/// The light count and method the thresholds hold for (the issue's "median cut, N = 256").
const LIGHTS: u32 = 256;
const METHOD: &str = "median-cut";

/// relMSE of each reference scene at [`LIGHTS`] lights by [`METHOD`], measured on lavapipe
/// (Mesa 22.3 llvmpipe, 2 cores) on 2026-12-16 with this test, with the default 32 shadow maps
/// shared by the 256 lights (`src/shadows/`), each at a resolution that follows its energy and
/// drawn from casters simplified to half a texel (`src/shadows/lod.rs`), a 4-tap blocker
/// search (`shaders/light_batch.frag`), and lights also in the band under the horizon that the
/// objects see past the ground's edge (`Scene::horizon_band`, the ground tested as the finite
/// square it is). The band lowered the errors by 0..8% (studio 0.012868 -> 0.012107, lobby
/// 0.002467 -> 0.002275) except the metal's, +5% (0.007389 -> 0.007775): the glossy reflection
/// switches over at the lights' spacing, which the wider cap raises (with a shadow map per
/// light and SSAA 2 the metal is unchanged, 0.002744 -> 0.002746). The reflected environment
/// then kept the band too (it was black under the horizon): chrome 0.033034 -> 0.031944.
/// The two outdoor metals (issue 12: a sharper and a rougher one under a low sun) were added
/// with these values measured the same day. Before shadow level of
/// detail (commit 446ef2b) they were bunny 0.003663, chrome 0.032958, forest 0.002368, metal
/// 0.007383, lobby 0.002543, studio 0.012817, sunrise 0.001875; with a map per light (commit
/// c7a49a5) bunny 0.003430, chrome 0.032026, forest 0.002226, metal 0.006894, lobby 0.002325,
/// studio 0.011654, sunrise 0.001837. The studio scenes are above 0.01 at SSAA 1: silhouette
/// aliasing against the box-filtered reference (`tools/accuracy_report.md`).
/// The glossy reflection then got the lights' shadows (the light batch takes away the share
/// of it that the lights around the mirror direction find hidden): chrome 0.031944 ->
/// 0.030027, silver 0.023935 -> 0.013375, the others unchanged. On 2026-12-17 each light got
/// the spread of the radiance it stands for, which widens the glossy lobes it meets, and the
/// environment reflection hands narrower lobes back to the lights (`shaders/include/brdf.glsl`,
/// `LOBE_WIDENING`, `reflection_weight`): chrome 0.030027 -> 0.025027, metal 0.007775 ->
/// 0.007353, bunny 0.003665 -> 0.003602, copper 0.004220 -> 0.004212, lobby 0.002275 ->
/// 0.002254, the others unchanged. Then the reflection's mirror ray, marched through the
/// G-buffer's depth (`mirror_ray_visible`), also hides it where the scene on screen blocks it:
/// silver 0.013375 -> 0.012382, chrome and the others unchanged. Then the reflection left out
/// what the ground hides from each point (`ground_hidden_share`, the band under the horizon
/// that only some points see past the ground's edge): silver 0.012382 -> 0.010270, chrome
/// 0.025027 -> 0.025042, the others unchanged. Then the G-buffer's geometry level of detail
/// (`probelight::scene::lod`): bunny 0.003602 -> 0.003593; and the glossy chain's tails from
/// 1024 texels above 4x the mean in groups (`src/env/glossy.rs`): chrome 0.025042 ->
/// 0.025080, silver 0.010270 -> 0.010280. On 2026-12-22 the outline's pixels against the
/// background got their covered share from the coverage pass (`probelight::passes::coverage`):
/// bunny 0.003593 -> 0.002901, chrome 0.025080 -> 0.020952, copper 0.004212 -> 0.002200,
/// forest 0.002470 -> 0.000907, metal 0.007353 -> 0.005046, lobby 0.002254 -> 0.001793,
/// silver 0.010280 -> 0.009325, studio 0.012107 -> 0.006859, sunrise 0.001807 -> 0.001256.
const MEASURED: &[(&str, f64)] = &[
    ("spot_bunny_warehouse", 0.002901),
    ("spot_chrome_studio", 0.020952),
    ("spot_copper_dawn", 0.002200),
    ("spot_forest_noground", 0.000907),
    ("spot_metal_bridge", 0.005046),
    ("spot_mixed_lobby", 0.001793),
    ("spot_silver_sunset", 0.009325),
    ("spot_studio", 0.006859),
    ("spot_sunrise", 0.001256),
];

/// Threshold = measured x 1.2: room for other drivers' rasterisation and shadow-map rounding
/// (a GPU's results differ from llvmpipe's in the last bits), small enough to catch a change
/// that makes any scene a fifth worse.
const MARGIN: f64 = 1.2;

fn reference_dir() -> PathBuf {
    common::repo().join("tests/reference")
}

/// The files a scene reads that are not there (paths in a scene file are relative to it).
fn missing_files(scene: &Path) -> Vec<PathBuf> {
    let file = SceneFile::load(scene).expect("reference scene parses");
    let dir = scene.parent().expect("a scene file has a folder");
    std::iter::once(&file.environment.path)
        .chain(file.objects.iter().map(|o| &o.path))
        .filter(|p| !p.starts_with(BUILTIN_PREFIX))
        .map(|p| dir.join(p))
        .filter(|p| !p.is_file())
        .collect()
}

/// The scene file of reference `name`, or `None` (reported by `common::missing_input`, which
/// fails under CI) when a file it reads is not there.
fn reference_scene(name: &str) -> Option<PathBuf> {
    let scene = reference_dir().join(format!("{name}.toml"));
    let missing = missing_files(&scene);
    if missing.is_empty() {
        return Some(scene);
    }
    common::missing_input(&format!(
        "{name}: {missing:?} (the shared assets are not beside the repository)"
    ));
    None
}

#[test]
fn reference_scenes_stay_below_their_relmse_threshold() {
    let renderer = common::renderer();
    let overrides = Overrides {
        lights: Some(LIGHTS),
        method: Some(METHOD.into()),
        ..Default::default()
    };
    let mut failures = Vec::new();
    let mut rendered = 0;
    for &(name, measured) in MEASURED {
        let Some(scene) = reference_scene(name) else {
            continue;
        };
        let job = Job::prepare(Some(&scene), &overrides).expect("reference scene loads");
        let image = common::render_job(&renderer, &job);
        let reference =
            read_exr(reference_dir().join(format!("{name}.exr"))).expect("reference EXR");
        let error = rel_mse(&image, &reference).expect("comparable images");
        let threshold = measured * MARGIN;
        eprintln!("{name}: relMSE {error:.6} (measured {measured:.6}, threshold {threshold:.6})");
        if error >= threshold {
            failures.push(format!(
                "{name}: relMSE {error:.6} >= threshold {threshold:.6}"
            ));
        }
        rendered += 1;
    }
    assert!(failures.is_empty(), "{}", failures.join("; "));
    if rendered == 0 {
        common::missing_input("every reference scene: no accuracy was checked");
    }
}

/// Every reference in `tests/reference/` has a threshold, so a new scene cannot go unchecked.
#[test]
fn every_reference_scene_has_a_threshold() {
    let mut scenes: Vec<String> = std::fs::read_dir(reference_dir())
        .expect("tests/reference")
        .filter_map(|entry| {
            let path = entry.expect("directory entry").path();
            let has_reference = path.extension().is_some_and(|e| e == "toml")
                && path.with_extension("exr").is_file();
            has_reference.then(|| {
                path.file_stem()
                    .expect("file name")
                    .to_string_lossy()
                    .into_owned()
            })
        })
        .collect();
    scenes.sort();
    let listed: Vec<&str> = MEASURED.iter().map(|&(name, _)| name).collect();
    assert_eq!(
        scenes, listed,
        "tests/reference/ and MEASURED list different scenes"
    );
}

/// The environment reflection lowers the error of a glossy scene: the chrome spot (roughness
/// 0.2) at 64 lights, whose spacing is wider than its lobe, against its reference, with the
/// reflection and with the lights carrying the whole specular lobe (`--no-reflection`).
/// Measured: 0.031 with, 0.085 without (at 256 lights, since the lights widen their lobes by
/// their spread, the lights carry the chrome's lobe themselves); the test asks for at least a
/// factor 2.
#[test]
fn environment_reflection_lowers_the_glossy_error() {
    let name = "spot_chrome_studio";
    let Some(scene) = reference_scene(name) else {
        return;
    };
    let renderer = common::renderer();
    let reference = read_exr(reference_dir().join(format!("{name}.exr"))).expect("reference EXR");
    let error = |no_reflection| {
        let overrides = Overrides {
            lights: Some(64),
            method: Some(METHOD.into()),
            no_reflection,
            ..Default::default()
        };
        let job = Job::prepare(Some(&scene), &overrides).expect("reference scene loads");
        rel_mse(&common::render_job(&renderer, &job), &reference).expect("comparable images")
    };
    let (with, without) = (error(false), error(true));
    eprintln!("{name}: relMSE {with:.6} with the reflection, {without:.6} without");
    assert!(
        with * 2.0 < without,
        "reflection: {with}, lights only: {without}"
    );
}

/// Issue 12's criterion: the glossy references reach relMSE 0.005 at the default light count
/// (64) with SSAA 2. Measured on 2026-12-17: metal 0.003658, copper 0.002018, silver 0.003605
/// (0.005757 before the reflection left out what the ground hides). The chrome does not
/// (0.016606: its reflection lacks the GGX tails of the broad, not very bright regions,
/// `tools/accuracy_report.md`, "Glossy metals"); it is held to its measured value x MARGIN.
#[test]
fn glossy_references_reach_the_issue_target_with_ssaa_2() {
    const TARGET: f64 = 0.005;
    let gated = [
        ("spot_metal_bridge", TARGET),
        ("spot_copper_dawn", TARGET),
        ("spot_silver_sunset", TARGET),
        ("spot_chrome_studio", 0.016606 * MARGIN),
    ];
    let renderer = common::renderer();
    let overrides = Overrides {
        ssaa: Some(2),
        ..Default::default()
    };
    let mut failures = Vec::new();
    for (name, threshold) in gated {
        let Some(scene) = reference_scene(name) else {
            continue;
        };
        let job = Job::prepare(Some(&scene), &overrides).expect("reference scene loads");
        let reference =
            read_exr(reference_dir().join(format!("{name}.exr"))).expect("reference EXR");
        let error = rel_mse(&common::render_job(&renderer, &job), &reference).unwrap();
        eprintln!("{name}, 64 lights, SSAA 2: relMSE {error:.6} (threshold {threshold:.6})");
        if error >= threshold {
            failures.push(format!("{name}: relMSE {error:.6} >= {threshold:.6}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("; "));
}

/// Geometry level of detail (`probelight::scene::lod`) keeps the error: the bunny (69k
/// triangles over about 40 x 40 of the 128 x 128 pixels) is drawn into the G-buffer as its
/// 24k-triangle copy at SSAA 1 and its 41k one at SSAA 2. Measured on 2026-12-17, relMSE with
/// / without: 0.004105 / 0.004120, and 0.001568 / 0.001568 with SSAA 2.
#[test]
fn geometry_level_of_detail_keeps_the_error() {
    let name = "spot_bunny_warehouse";
    let Some(scene) = reference_scene(name) else {
        return;
    };
    let renderer = common::renderer();
    let reference = read_exr(reference_dir().join(format!("{name}.exr"))).expect("reference EXR");
    for ssaa in [1, 2] {
        let error = |no_geometry_lod| {
            let overrides = Overrides {
                ssaa: Some(ssaa),
                no_geometry_lod,
                ..Default::default()
            };
            let job = Job::prepare(Some(&scene), &overrides).expect("reference scene loads");
            rel_mse(&common::render_job(&renderer, &job), &reference).unwrap()
        };
        let (simplified, full) = (error(false), error(true));
        eprintln!("{name}, SSAA {ssaa}: relMSE {simplified:.6} simplified, {full:.6} in full");
        assert!(
            simplified <= 1.01 * full,
            "SSAA {ssaa}: {simplified} simplified against {full} in full"
        );
    }
}

/// Supersampled frames accumulate to the box filter of the pixel: each frame's jitter moves
/// the S x S samples within their own cells (`accumulate::frame_view_projection`), so with SSAA
/// 2 the mean of 4 frames is closer to the reference than one frame. Measured on the studio
/// (64 lights): 0.0075 after one frame, 0.0040 after 4; with a jitter of a whole output pixel
/// (the filter widened to 1.5 pixels) 0.018 after 4, the ground's far edge smeared into the
/// black curtains above it. With the coverage pass (2026-12-22): 0.00526 and 0.00346.
#[test]
fn supersampled_frames_accumulate_to_the_box_filter() {
    let renderer = common::renderer();
    let name = "spot_studio";
    let Some(scene) = reference_scene(name) else {
        return;
    };
    let reference = read_exr(reference_dir().join(format!("{name}.exr"))).expect("reference EXR");
    let overrides = Overrides {
        lights: Some(64),
        ssaa: Some(2),
        no_glow: true,
        ..Default::default()
    };
    let job = Job::prepare(Some(&scene), &overrides).expect("reference scene loads");
    let errors: Vec<f64> = [1, 4]
        .iter()
        .map(|&frames| rel_mse(&common::accumulated(&renderer, &job, frames), &reference).unwrap())
        .collect();
    eprintln!("{name}, SSAA 2: relMSE after 1 and 4 frames {errors:?}");
    assert!(
        errors[1] < 0.7 * errors[0],
        "{name}, SSAA 2, after 1 and 4 frames: {errors:?}"
    );
}

/// Progressive refinement beats brute force: the mean of 16 frames of 64 lights (each frame
/// with a sub-pixel jitter and its lights at texels drawn from their regions,
/// `probelight::accumulate`) reaches less than half the error of one frame of 256 lights with
/// SSAA 2 (issue 11's goal). Measured: sunrise 0.00021 against 0.00062, lobby 0.00028 against
/// 0.00097, bunny 0.00035 against 0.00115. The studio's silhouettes against the black curtains
/// want more than 16 samples (0.0037 against 0.0066 with frames of SSAA 1); with SSAA 2 in
/// each accumulated frame (supersampling its edge pixels only) it gets there: 0.002925 against
/// 0.006604 (2026-12-17). With the coverage pass in the first four frames and in the single
/// frame (2026-12-22): sunrise 0.000179 against 0.000496, lobby 0.000257 against 0.000850,
/// bunny 0.000339 against 0.000947, studio 0.002052 against 0.004235.
#[test]
fn sixteen_accumulated_frames_beat_one_frame_of_four_times_the_lights() {
    let renderer = common::renderer();
    for (name, accumulated_ssaa) in [
        ("spot_sunrise", 1),
        ("spot_mixed_lobby", 1),
        ("spot_bunny_warehouse", 1),
        ("spot_studio", 2),
    ] {
        let Some(scene) = reference_scene(name) else {
            continue;
        };
        let reference =
            read_exr(reference_dir().join(format!("{name}.exr"))).expect("reference EXR");
        let job = |lights, ssaa| {
            let overrides = Overrides {
                lights: Some(lights),
                ssaa: Some(ssaa),
                ..Default::default()
            };
            Job::prepare(Some(&scene), &overrides).expect("reference scene loads")
        };
        let brute = rel_mse(&common::render_job(&renderer, &job(256, 2)), &reference).unwrap();
        let mean = common::accumulated(&renderer, &job(64, accumulated_ssaa), 16);
        let accumulated = rel_mse(&mean, &reference).unwrap();
        eprintln!(
            "{name}: 16 frames of 64 lights (SSAA {accumulated_ssaa}) {accumulated:.6}, \
             256 lights SSAA 2 {brute:.6}"
        );
        assert!(
            accumulated < 0.5 * brute,
            "{name}: 16 frames of 64 lights {accumulated}, one of 256 lights with SSAA 2 {brute}"
        );
    }
}

/// Defaults a user can trust (issue 10): a plain `render` of a reference (no option: 64
/// lights, SSAA 1, a mean of frames until it has converged, `accumulate::RENDER_FRAMES`)
/// reaches relMSE 0.003 on every reference but the chrome, whose error is the glossy
/// reflection's (issue 12) and is gated at its measured value. Measured (2026-12-22,
/// fourteenth session; frames, and one frame's error in brackets): studio 0.002341 (32;
/// 0.007776), sunrise 0.000286 (8; 0.001790), lobby 0.000457 (8; 0.002514), forest 0.000701
/// (4; 0.000913), bunny 0.000727 (8; 0.003391), metal 0.000921 (32; 0.005741), silver
/// 0.002237 (16; 0.009941), copper 0.000609 (8; 0.002718), chrome 0.009999 (32; 0.023775).
/// Then the mean's later frames gave the lights part of the reflection's share
/// (`frame_reflection_weight` in `shaders/include/brdf.glsl`): chrome 0.005216 (64), silver
/// 0.002290 (16), the others unchanged.
#[test]
fn a_plain_render_reaches_relmse_0_003() {
    const TARGET: f64 = 0.003;
    const CHROME: (&str, f64) = ("spot_chrome_studio", 0.005216);
    let renderer = common::renderer();
    let mut failures = Vec::new();
    for &(name, _) in MEASURED {
        let Some(scene) = reference_scene(name) else {
            continue;
        };
        let job = Job::prepare(Some(&scene), &Overrides::default()).expect("reference scene loads");
        let (image, frames) =
            common::accumulated_as(&renderer, &job, probelight::accumulate::RENDER_FRAMES);
        let reference =
            read_exr(reference_dir().join(format!("{name}.exr"))).expect("reference EXR");
        let error = rel_mse(&image, &reference).expect("comparable images");
        let threshold = if name == CHROME.0 {
            CHROME.1 * MARGIN
        } else {
            TARGET
        };
        eprintln!("{name}: relMSE {error:.6} after {frames} frames (threshold {threshold:.6})");
        if error >= threshold {
            failures.push(format!("{name}: relMSE {error:.6} >= {threshold:.6}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("; "));
}

/// The coverage pass (`passes::coverage`) weighs each pixel on the scene's outline against the
/// background by the share of it the geometry covers, counted on a 4 x 4 grid: at SSAA 1 and 2
/// the default scene comes much closer to the same scene supersampled 8 x 8 (whose 64 samples
/// make that share nearly exact), and only pixels on the outline change.
#[test]
fn coverage_brings_the_outline_toward_a_finely_supersampled_image() {
    let renderer = common::renderer();
    let render = |ssaa: u32, no_coverage: bool| {
        let overrides = Overrides {
            width: Some(96),
            height: Some(96),
            ssaa: Some(ssaa),
            no_coverage,
            no_glow: true,
            ..Default::default()
        };
        common::render_job(&renderer, &Job::prepare(None, &overrides).unwrap())
    };
    let fine = render(8, true);
    for ssaa in [1, 2] {
        let covered = render(ssaa, false);
        let sampled = render(ssaa, true);
        let (with, without) = (
            rel_mse(&covered, &fine).unwrap(),
            rel_mse(&sampled, &fine).unwrap(),
        );
        let changed = covered
            .rgb
            .iter()
            .zip(&sampled.rgb)
            .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| (x - y).abs() > 1e-6))
            .count();
        let pixels = covered.width * covered.height;
        eprintln!(
            "SSAA {ssaa}: relMSE against SSAA 8 {with:.5} with coverage, {without:.5} without; \
             {changed} of {pixels} pixels changed"
        );
        assert!(
            with < 0.6 * without,
            "SSAA {ssaa}: coverage took the outline's error from {without:.5} only to {with:.5}"
        );
        assert!(
            changed > 0 && changed * 20 < pixels,
            "SSAA {ssaa}: {changed} of {pixels} pixels changed; only the outline's should"
        );
    }
    common::assert_no_validation_messages(&renderer);
}
