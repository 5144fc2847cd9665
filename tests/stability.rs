//! Numerical stability on lavapipe with the validation layer on: pathological environment
//! maps and exposures render finite images, and the fp16 HDR target's accumulation error over
//! 1024 lights is measured against fp32.

mod common;

use std::path::{Path, PathBuf};

use ash::vk;
use common::{render_with, renderer};
use probelight::frame::{self, FrameSettings, Output};
use probelight::job::{Job, Overrides};
use probelight::metrics::{rel_mse, tone_map_srgb8, write_exr, Image};
use probelight::renderer::Renderer;
use probelight::vk::ContextOptions;

/// The spot model on a ground plane under the environment map `map_path`, 64 x 64 pixels.
fn spot_under(name: &str, map_path: &Path, overrides: &Overrides) -> Job {
    let dir = common::temp_dir(&format!("stability-{name}"));
    let spot = common::repo().join("assets/spot.glb");
    let scene = format!(
        r#"
[environment]
path = {map:?}
[camera]
position = [0.0, 0.6, 1.6]
target = [0.0, 0.35, 0.0]
fov_y_deg = 40.0
[[object]]
path = {spot:?}
[ground]
enabled = true
[render]
width = 64
height = 64
lights = 32
shadow_res = 256
"#,
        map = map_path.display().to_string(),
        spot = spot.display().to_string(),
    );
    Job::prepare(Some(&common::write_scene(&dir, &scene)), overrides).unwrap()
}

/// Writes `map` as `NAME.exr` in a temporary folder.
fn synthetic_map(name: &str, map: &Image) -> PathBuf {
    let dir = common::temp_dir("stability-maps");
    let path = dir.join(format!("{name}.exr"));
    write_exr(&path, map).unwrap();
    path
}

/// A 512 x 256 sky of radiance 0.5 with one texel of `peak` above the horizon.
fn one_bright_texel(peak: [f32; 3]) -> Image {
    let mut map = Image::filled(512, 256, [0.5; 3]);
    map.rgb[60 * 512 + 200] = peak;
    map
}

/// The maps the issue names: the shared sun-like maps and synthetic extremes.
fn pathological_maps() -> Vec<(String, PathBuf)> {
    let mut maps = vec![
        (
            "sunrise".to_owned(),
            common::repo().join("tests/assets/sunrise.exr"),
        ),
        (
            "studio".to_owned(),
            common::repo().join("assets/studio.exr"),
        ),
    ];
    if let Some(shared) = common::shared_assets() {
        for name in ["sunrise", "studio"] {
            let path = shared.join(format!("hdri/{name}.exr"));
            if path.exists() {
                maps.push((format!("shared {name}"), path));
            }
        }
    } else {
        common::missing_input(
            "../shared/assets (only the repository's sunrise and studio maps are tested)",
        );
    }
    let synthetic = [
        ("texel-60000", one_bright_texel([60000.0; 3])),
        ("texel-1e6", one_bright_texel([1e6; 3])),
        ("texel-3e38", one_bright_texel([3e38; 3])),
        (
            "non-finite",
            one_bright_texel([f32::NAN, f32::INFINITY, f32::NEG_INFINITY]),
        ),
        ("black", Image::filled(512, 256, [0.0; 3])),
        ("1x1", Image::filled(1, 1, [1.0, 0.5, 0.25])),
        ("constant-1e6", Image::filled(64, 32, [1e6; 3])),
    ];
    for (name, map) in synthetic {
        maps.push((name.to_owned(), synthetic_map(name, &map)));
    }
    maps
}

fn render_ldr(r: &Renderer, job: &Job, settings: &FrameSettings) -> Vec<u8> {
    let mut scene = job.upload(r, settings).unwrap();
    let frame = frame::render(r, &scene, settings);
    scene.destroy(&r.ctx);
    common::assert_no_validation_messages(r);
    frame.unwrap().ldr_rgba
}

fn assert_finite(what: &str, image: &Image) {
    let bad = image
        .rgb
        .iter()
        .flatten()
        .filter(|v| !(v.is_finite() && **v >= 0.0))
        .count();
    assert_eq!(
        bad, 0,
        "{what}: {bad} channel values are not finite and non-negative"
    );
}

/// Every pathological map renders a finite, non-negative HDR image in each configuration that
/// reads the scene's HDR target differently (raw, resolved, glowing, many blended batches), and
/// the exposure extremes (1e-4, 1e4) tone-map it pixel by pixel as `1 - exp(-E c)` says.
#[test]
fn pathological_maps_render_finite() {
    let r = renderer();
    let configurations = [
        (
            "plain",
            Overrides {
                no_glow: true,
                ..Default::default()
            },
        ),
        (
            "ssaa 2 + glow",
            Overrides {
                ssaa: Some(2),
                ..Default::default()
            },
        ),
        (
            "batch 1",
            Overrides {
                batch: Some(1),
                no_glow: true,
                ..Default::default()
            },
        ),
    ];
    for (name, map) in pathological_maps() {
        for (configuration, overrides) in &configurations {
            let job = spot_under(&name, &map, overrides);
            let image = common::render_job(&r, &job);
            let peak = image.rgb.iter().flatten().fold(0.0f32, |a, &b| a.max(b));
            eprintln!(
                "{name}, {configuration}: {} lights, peak {peak}",
                job.lights.lights.len()
            );
            assert_finite(&format!("{name}, {configuration}"), &image);
            if name == "black" {
                assert!(
                    image.rgb.iter().flatten().all(|v| *v == 0.0),
                    "a black map renders black"
                );
            }
        }
        // The extremes tone-map the same HDR image to a dark and a bright one: each pixel as
        // `1 - exp(-E c)` of its HDR value says, to one 8-bit step (fp16 against f32).
        let job = spot_under(&name, &map, &Overrides::default());
        let hdr = common::render_job(&r, &job);
        for exposure in [1e-4, 1e4] {
            let settings = FrameSettings {
                exposure,
                ..job.settings(Output::Ldr).unwrap()
            };
            let ldr = render_ldr(&r, &job, &settings);
            let expected = tone_map_srgb8(&hdr, exposure).unwrap();
            // RGBA against RGB.
            assert_eq!(
                ldr.len() / 4,
                expected.len() / 3,
                "{name}: exposure {exposure}"
            );
            let rgb = ldr.chunks_exact(4).flat_map(|p| &p[..3]);
            let worst = rgb
                .zip(&expected)
                .map(|(a, b)| (i32::from(*a) - i32::from(*b)).abs())
                .max()
                .unwrap_or(0);
            assert!(
                worst <= 1,
                "{name}: exposure {exposure}: a pixel is {worst} 8-bit steps off 1 - exp(-E c)"
            );
        }
    }
}

/// A map as wide as the device allows (the loader caps the texel count, so it is a strip).
#[test]
fn map_at_the_device_maximum_width_renders() {
    let r = renderer();
    let width = r.ctx.properties.limits.max_image_dimension2_d as usize;
    let map = synthetic_map("widest", &Image::filled(width, 8, [1.0; 3]));
    let job = spot_under("widest", &map, &Overrides::default());
    assert_finite("widest map", &common::render_job(&r, &job));
}

fn fp32_renderer() -> Renderer {
    let options = ContextOptions {
        validation: true,
        sync_validation: true,
        device: std::env::var("PROBELIGHT_DEVICE").ok(),
        surface_extensions: Vec::new(),
    };
    Renderer::new(&options, vk::Format::R32G32B32A32_SFLOAT).expect("an RGBA32F HDR target")
}

/// Largest relative difference over channels whose reference is above `floor`.
fn max_relative_error(x: &Image, reference: &Image, floor: f32) -> f32 {
    x.rgb
        .iter()
        .flatten()
        .zip(reference.rgb.iter().flatten())
        .filter(|(_, r)| **r > floor)
        .map(|(a, r)| (a - r).abs() / r)
        .fold(0.0, f32::max)
}

/// 1024 lights accumulated in the fp16 HDR target against fp32: in one pass (the sum is fp32
/// in the shader, rounded once), in 32 passes of 32 and in 256 passes of 4 (the paper's batch:
/// every blend rounds the running sum to fp16, and an addend below half an ulp of the sum is
/// lost, so the error grows with the number of passes and is biased low). Prints relMSE and the
/// largest relative error.
#[test]
fn accumulating_1024_lights_in_fp16_against_fp32() {
    let fp16 = renderer();
    let fp32 = fp32_renderer();
    // relMSE bounds about 3x the measured values (lavapipe, 2026-12-17: 1.44e-7, 4.76e-5 and
    // 1.54e-3), so that a change which makes the accumulation worse by more shows.
    for (batch, rel_mse_bound) in [(1024, 5e-7), (32, 1.5e-4), (4, 5e-3)] {
        let overrides = Overrides {
            lights: Some(1024),
            batch: Some(batch),
            no_shadows: true,
            no_glow: true,
            ..Default::default()
        };
        let job = common::job("spot_studio.toml", &overrides);
        let settings = job.settings(Output::Hdr).unwrap();
        let half = render_with(&fp16, &job, &settings);
        let full = render_with(&fp32, &job, &settings);
        assert_finite("fp32", &full);
        let error = rel_mse(&half, &full).unwrap();
        let worst = max_relative_error(&half, &full, 1e-3);
        let passes = 1024 / batch;
        eprintln!("1024 lights in {passes} passes of {batch}: fp16 vs fp32 relMSE {error:.3e}, max relative error {worst:.3e}");
        // Each blend rounds by at most half an ulp of the sum, 2^-11 relative, and the
        // coverage resolve once more on the outline (measured 0.65, 0.83 and 0.68 of the
        // blends' bound before that resolve was there; 1024 in one pass 0.0015237 since).
        assert!(
            worst <= (passes + 1) as f32 * 2f32.powi(-11) + 1e-3,
            "batch {batch}: max relative error {worst}"
        );
        assert!(error < rel_mse_bound, "batch {batch}: relMSE {error}");
    }
}
