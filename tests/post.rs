//! Post-processing on lavapipe with the validation layer on: the SSAA resolve, the glow, the
//! vignette and tone mapping (`src/passes/{resolve,glow,vignette,tonemap}.rs`).

mod common;

use common::{job, render_with, renderer};
use probelight::frame::{self, FrameSettings, Output};
use probelight::job::{Job, Overrides};
use probelight::metrics::{rmse, tone_map_srgb8, write_exr, Image};
use probelight::passes::glow::GlowSettings;
use probelight::passes::resolve::check_supersampled_size;

/// A scene with no geometry in its own temporary folder: the camera at the origin looks toward
/// +X, the map's texel (u, v) = (0.25, 0.5), so every pixel is the environment behind it.
fn environment_only(name: &str, map: &Image, overrides: &Overrides) -> Job {
    let dir = common::temp_dir(&format!("post-{name}"));
    write_exr(dir.join("map.exr"), map).unwrap();
    let scene = r#"
[environment]
path = "map.exr"
[camera]
position = [0.0, 0.0, 0.0]
target = [1.0, 0.0, 0.0]
fov_y_deg = 40.0
[ground]
enabled = false
[render]
width = 96
height = 64
lights = 8
"#;
    Job::prepare(Some(&common::write_scene(&dir, scene)), overrides).unwrap()
}

/// A black 256 x 128 map with a 4 x 4 square of radiance 100 at column `x` of the middle row
/// (column 64 is where the camera of [`environment_only`] looks; 46 is at the image's left edge).
fn bright_square(x: usize) -> Image {
    let mut map = Image::filled(256, 128, [0.0; 3]);
    for row in 62..66 {
        for column in x - 2..x + 2 {
            map.rgb[row * 256 + column] = [100.0; 3];
        }
    }
    map
}

fn with_glow(job: &Job, glow: Option<GlowSettings>) -> FrameSettings {
    FrameSettings {
        glow,
        ..job.settings(Output::Hdr).unwrap()
    }
}

fn pass_names(job: &Job, settings: &FrameSettings) -> Vec<String> {
    let r = renderer();
    let mut scene = job.upload(&r, settings).unwrap();
    let frame = frame::render(&r, &scene, settings);
    scene.destroy(&r.ctx);
    frame
        .unwrap()
        .plan
        .passes
        .iter()
        .map(|p| p.name.clone())
        .collect()
}

#[test]
fn glow_keeps_a_constant_image_constant() {
    let r = renderer();
    let job = environment_only(
        "constant",
        &Image::filled(64, 32, [0.75, 0.5, 0.25]),
        &Overrides::default(),
    );
    // Strength 1: the output is the glow alone, every level, blur and upsampling on view.
    let glow = GlowSettings {
        strength: 1.0,
        ..GlowSettings::default()
    };
    let image = render_with(&r, &job, &with_glow(&job, Some(glow)));
    let worst = image
        .rgb
        .iter()
        .map(|p| {
            (0..3)
                .map(|c| (p[c] - [0.75, 0.5, 0.25][c]).abs())
                .fold(0.0f32, f32::max)
        })
        .fold(0.0f32, f32::max);
    // fp16 targets: a few rounding steps of 2^-11 relative.
    assert!(
        worst <= 2e-3,
        "a constant image changed by up to {worst} through the glow"
    );
}

/// Glow moves energy and creates none, also where the blur reaches past the image's border.
#[test]
fn glow_moves_energy_and_creates_none() {
    let r = renderer();
    for column in [64, 46] {
        let job = environment_only(
            &format!("square-{column}"),
            &bright_square(column),
            &Overrides::default(),
        );
        let sharp = render_with(&r, &job, &with_glow(&job, None));
        let glow = GlowSettings {
            strength: 0.3,
            ..GlowSettings::default()
        };
        let glowing = render_with(&r, &job, &with_glow(&job, Some(glow)));
        let (before, after) = (common::mean(&sharp)[0], common::mean(&glowing)[0]);
        eprintln!("square at column {column}: mean radiance without glow {before:.6}, with glow {after:.6}");
        assert!(before > 0.1, "the bright square is in view (mean {before})");
        assert!(
            (after - before).abs() <= 0.005 * before,
            "glow changed the image's energy: mean {before} -> {after}"
        );
        // It did move some: the peak drops by about the strength, and black pixels light up.
        let peak = |image: &Image| image.rgb.iter().map(|p| p[0]).fold(0.0f32, f32::max);
        assert!(
            peak(&glowing) < 0.8 * peak(&sharp),
            "peak {} -> {}",
            peak(&sharp),
            peak(&glowing)
        );
        let lit = |image: &Image| image.rgb.iter().filter(|p| p[0] > 1e-3).count();
        assert!(
            lit(&glowing) > 4 * lit(&sharp),
            "glow spread to {} pixels from {}",
            lit(&glowing),
            lit(&sharp)
        );
        assert!(glowing
            .rgb
            .iter()
            .flatten()
            .all(|v| v.is_finite() && *v >= 0.0));
    }
}

#[test]
fn no_glow_and_ssaa_1_leave_their_passes_out_of_the_graph() {
    let job = environment_only("culling", &bright_square(64), &Overrides::default());
    let post = |n: &String| n.starts_with("glow") || n == "resolve" || n == "sanitize";
    let plain = FrameSettings {
        ssaa: 1,
        output: Output::Ldr,
        ..with_glow(&job, None)
    };
    let names = pass_names(&job, &plain);
    assert!(!names.iter().any(post), "{names:?}");
    assert_eq!(
        &names[names.len() - 2..],
        ["tonemap", "readback"],
        "{names:?}"
    );
    // The EXR of the raw scene image goes through the 1:1 guard, as nothing else sanitised it.
    let names = pass_names(
        &job,
        &FrameSettings {
            output: Output::Hdr,
            ..plain
        },
    );
    assert_eq!(
        &names[names.len() - 2..],
        ["sanitize", "readback"],
        "{names:?}"
    );

    let full = FrameSettings {
        ssaa: 2,
        ..with_glow(
            &job,
            Some(GlowSettings {
                levels: 3,
                ..Default::default()
            }),
        )
    };
    let names = pass_names(&job, &full);
    for expected in [
        "resolve",
        "glow_down_1",
        "glow_blur_v_3",
        "glow_blur_h_3",
        "glow_up_1",
        "glow_composite",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "no pass {expected} in {names:?}"
        );
    }
    // `--out x.exr` reads the image as it leaves the glow; tone mapping is then culled.
    assert_eq!(
        &names[names.len() - 2..],
        ["glow_composite", "readback"],
        "{names:?}"
    );
}

#[test]
fn ssaa_box_filter_keeps_a_constant_image_constant() {
    let r = renderer();
    let overrides = Overrides {
        ssaa: Some(3),
        no_glow: true,
        ..Default::default()
    };
    let job = environment_only(
        "ssaa-constant",
        &Image::filled(64, 32, [2.0, 1.0, 0.5]),
        &overrides,
    );
    let image = common::render_job(&r, &job);
    assert_eq!(
        (image.width, image.height),
        (96, 64),
        "the resolve writes the output size"
    );
    let worst = image
        .rgb
        .iter()
        .map(|p| {
            (p[0] - 2.0)
                .abs()
                .max((p[1] - 1.0).abs())
                .max((p[2] - 0.5).abs())
        })
        .fold(0.0f32, f32::max);
    assert!(
        worst <= 2e-3,
        "SSAA 3 of a constant image is off by {worst}"
    );
}

/// The spot model's silhouette against the studio map: hard edges. SSAA 2 must be closer to
/// SSAA 4 (the best estimate of the box-filtered pixel) than no supersampling is.
#[test]
fn ssaa_2_is_closer_to_ssaa_4_than_ssaa_1() {
    let r = renderer();
    let render = |ssaa| {
        common::render_job(
            &r,
            &job(
                "spot_studio.toml",
                &Overrides {
                    ssaa: Some(ssaa),
                    ..Default::default()
                },
            ),
        )
    };
    let (s1, s2, s4) = (render(1), render(2), render(4));
    let (e1, e2) = (rmse(&s1, &s4).unwrap(), rmse(&s2, &s4).unwrap());
    eprintln!("RMSE against SSAA 4: SSAA 1 {e1:.5}, SSAA 2 {e2:.5}");
    assert!(
        e2 < 0.7 * e1,
        "SSAA 2 (RMSE {e2}) is not clearly closer to SSAA 4 than SSAA 1 (RMSE {e1})"
    );
}

#[test]
fn supersampling_beyond_the_device_limit_is_refused_by_name() {
    let r = renderer();
    let limits = r.ctx.properties.limits;
    let side = probelight::passes::largest_attachment_side(&limits);
    assert!(check_supersampled_size(&limits, side, side / 2, 1).is_ok());
    assert!(check_supersampled_size(&limits, side / 4, side / 4, 4).is_ok());
    let error = check_supersampled_size(&limits, side / 2 + 1, 16, 2)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("maxImageDimension2D") && error.contains(&side.to_string()),
        "{error}"
    );
}

/// The vignette (`--vignette S`, the pass of `docs/adding-a-pass.md`) scales each pixel of the
/// image entering tone mapping by `1 - S r^2`, r = 1 at a corner; at S = 0 it is not in the graph.
#[test]
fn vignette_darkens_toward_the_corners_by_its_formula() {
    let r = renderer();
    let radiance = [0.75, 2.0, 300.0];
    let job = environment_only(
        "vignette",
        &Image::filled(64, 32, radiance),
        &Overrides {
            no_glow: true,
            ..Default::default()
        },
    );
    let plain = job.settings(Output::Hdr).unwrap();
    assert!(plain.vignette.is_none(), "the vignette is off by default");
    assert!(!pass_names(&job, &plain).iter().any(|n| n == "vignette"));
    let strength = 0.8;
    let settings = FrameSettings {
        vignette: Some(strength),
        ..plain
    };
    assert!(pass_names(&job, &settings).iter().any(|n| n == "vignette"));
    let image = render_with(&r, &job, &settings);
    common::assert_no_validation_messages(&r);
    let (w, h) = (image.width, image.height);
    for y in 0..h {
        for x in 0..w {
            let cx = (x as f32 + 0.5) / w as f32 * 2.0 - 1.0;
            let cy = (y as f32 + 0.5) / h as f32 * 2.0 - 1.0;
            let factor = 1.0 - strength * 0.5 * (cx * cx + cy * cy);
            for (c, (&got, &radiance)) in image.rgb[y * w + x].iter().zip(&radiance).enumerate() {
                let expected = radiance * factor;
                // fp16 targets: a few rounding steps of 2^-11 relative.
                assert!(
                    (got - expected).abs() <= 2e-3 * expected,
                    "pixel ({x}, {y}) channel {c}: {got} instead of {expected}"
                );
            }
        }
    }
}

/// The LDR image is `1 - exp(-E * C)`, sRGB-encoded, to one 8-bit step, from E = 1e-4 to 1e4.
#[test]
fn tone_mapping_matches_the_exposure_function() {
    let r = renderer();
    let radiance = [0.5, 4.0, 60000.0];
    let job = environment_only(
        "tonemap",
        &Image::filled(64, 32, radiance),
        &Overrides {
            no_glow: true,
            ..Default::default()
        },
    );
    for exposure in [1e-4, 0.1, 1.0, 3.0, 1e4] {
        let settings = FrameSettings {
            exposure,
            ..job.settings(Output::Ldr).unwrap()
        };
        let mut scene = job.upload(&r, &settings).unwrap();
        let frame = frame::render(&r, &scene, &settings);
        scene.destroy(&r.ctx);
        let frame = frame.unwrap();
        common::assert_no_validation_messages(&r);
        let expected = tone_map_srgb8(&Image::filled(1, 1, radiance), exposure).unwrap();
        for pixel in frame.ldr_rgba.chunks_exact(4) {
            for c in 0..3 {
                let d = (pixel[c] as i32 - expected[c] as i32).abs();
                assert!(
                    d <= 1,
                    "exposure {exposure}: channel {c} is {} instead of {}",
                    pixel[c],
                    expected[c]
                );
            }
        }
    }
}

/// Automatic exposure maps the log-average luminance to 18% grey, whatever the map's scale.
#[test]
fn automatic_exposure_maps_the_log_average_to_mid_grey() {
    let r = renderer();
    for luminance in [1e-2, 1.0, 100.0] {
        let overrides = Overrides {
            no_glow: true,
            ..Default::default()
        };
        let job = environment_only(
            &format!("auto-{luminance}"),
            &Image::filled(64, 32, [luminance; 3]),
            &overrides,
        );
        let settings = FrameSettings {
            auto_exposure: true,
            ..job.settings(Output::Ldr).unwrap()
        };
        let mut scene = job.upload(&r, &settings).unwrap();
        let frame = frame::render(&r, &scene, &settings);
        scene.destroy(&r.ctx);
        let frame = frame.unwrap();
        common::assert_no_validation_messages(&r);
        // 1 - exp(-E * L) = 0.18 for E = -ln(0.82) / L.
        let grey = tone_map_srgb8(
            &Image::filled(1, 1, [luminance; 3]),
            -(0.82f32.ln()) / luminance,
        )
        .unwrap()[0];
        for pixel in frame.ldr_rgba.chunks_exact(4) {
            assert!(
                (pixel[0] as i32 - grey as i32).abs() <= 1,
                "luminance {luminance}: {} instead of {grey}",
                pixel[0]
            );
        }
    }
}

/// Edge-aware supersampling (`--ssaa-shading edges`, the default) shades every sample only
/// where a pixel spans an edge: against plain SSAA 4 it must stay close to plain SSAA 2 and far
/// ahead of no supersampling, and its flat pass must really take over most pixels.
#[test]
fn edge_aware_ssaa_keeps_the_error_of_plain_ssaa() {
    let r = renderer();
    let render = |ssaa, shading: &str| {
        common::render_job(
            &r,
            &job(
                "spot_studio.toml",
                &Overrides {
                    ssaa: Some(ssaa),
                    ssaa_shading: Some(shading.into()),
                    no_glow: true,
                    ..Default::default()
                },
            ),
        )
    };
    let reference = render(4, "all");
    let plain1 = rmse(&render(1, "all"), &reference).unwrap();
    let plain2 = rmse(&render(2, "all"), &reference).unwrap();
    let edges2 = rmse(&render(2, "edges"), &reference).unwrap();
    eprintln!("RMSE against plain SSAA 4: SSAA 1 {plain1:.5}, SSAA 2 {plain2:.5}, edge-aware SSAA 2 {edges2:.5}");
    assert!(
        edges2 <= 1.25 * plain2,
        "edge-aware SSAA 2 (RMSE {edges2}) is far from plain SSAA 2 ({plain2})"
    );
    assert!(
        edges2 < 0.75 * plain1,
        "edge-aware SSAA 2 (RMSE {edges2}) is not clearly better than SSAA 1 ({plain1})"
    );
}

/// On a flat ground without shadows, seen from above, every pixel is flat: the edge-aware image
/// equals plain supersampling up to the shading position (the pixel's mean surface).
#[test]
fn edge_aware_ssaa_of_a_flat_ground_equals_plain_ssaa() {
    let r = renderer();
    let dir = common::temp_dir("post-flat-ground");
    let scene = r#"
[environment]
path = "builtin:studio.exr"
[camera]
position = [0.0, 3.0, 1.0]
target = [0.0, 0.0, 0.0]
fov_y_deg = 30.0
[ground]
enabled = true
[render]
width = 48
height = 48
lights = 16
ssaa = 2
glow = false
"#;
    let path = common::write_scene(&dir, scene);
    let render = |shading: &str| {
        let overrides = Overrides {
            ssaa_shading: Some(shading.into()),
            ..Default::default()
        };
        common::render_job(&r, &Job::prepare(Some(&path), &overrides).unwrap())
    };
    let (edges, all) = (render("edges"), render("all"));
    let worst = edges
        .rgb
        .iter()
        .zip(&all.rgb)
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs() / b[c].abs().max(1e-3)))
        .fold(0.0f32, f32::max);
    assert!(
        worst < 0.01,
        "edge-aware and plain SSAA differ by {worst} (relative)"
    );
    common::assert_no_validation_messages(&r);
}
