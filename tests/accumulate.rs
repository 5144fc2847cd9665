//! Progressive refinement (`render --accumulate K`): the light sets of later frames stand for
//! the same map as the first, and the mean of K frames converges toward the reference.

mod common;

use probelight::accumulate::FrameLights;
use probelight::job::{Job, Overrides};

/// Luminance of a light's `rgb`.
fn luminance(light: &probelight::env::Light) -> f64 {
    probelight::env::luminance(light.rgb)
}

/// Every frame's lights carry the map's energy, and the mean of the later frames' lights
/// (each at a texel drawn from its region, stratified over the frames) converges to the
/// map's exact irradiance, where the first frame's lights (at the regions' centroids) are off
/// (measured: up 0.45% -> 0.06%; facing down and away 12% -> 4% after 32 frames).
#[test]
fn later_frames_converge_to_the_maps_irradiance() {
    const FRAMES: u32 = 33;
    let overrides = Overrides {
        keep_dim_lights: std::env::var_os("KEEP").is_some(),
        ..Default::default()
    };
    let job = Job::prepare(None, &overrides).expect("the built-in scene");
    let frame_lights = FrameLights::default();
    let first = frame_lights.light_set(&job, 0);
    assert_eq!(first, job.lights.lights);
    let map = &job.environment;
    let rows = job.lights.cap.rows(map.height);
    // Irradiance (luminance) at normal `n`: of the map over the lights' cap, and of lights.
    let exact = |n: glam::DVec3| -> f64 {
        (0..rows)
            .flat_map(|y| (0..map.width).map(move |x| (x, y)))
            .map(|(x, y)| {
                probelight::env::luminance(map.texels[y * map.width + x])
                    * map.texel_solid_angle(y)
                    * n.dot(map.texel_direction(x, y)).max(0.0)
            })
            .sum()
    };
    let of_lights = |lights: &[probelight::env::Light], n: glam::DVec3| -> f64 {
        lights
            .iter()
            .map(|l| luminance(l) * n.dot(l.dir.as_dvec3()).max(0.0))
            .sum()
    };
    let total = |lights: &[probelight::env::Light]| lights.iter().map(luminance).sum::<f64>();
    let later: Vec<_> = (1..FRAMES)
        .map(|k| frame_lights.light_set(&job, k))
        .collect();
    for (k, lights) in later.iter().enumerate() {
        assert_ne!(*lights, first, "frame {} has a new light set", k + 1);
        let rel = (total(lights) - total(&first)).abs() / total(&first);
        assert!(rel < 1e-4, "frame {}: energy off by {rel}", k + 1);
    }
    let normals = [
        glam::DVec3::Y,
        glam::DVec3::X,
        glam::DVec3::new(-0.6, 0.3, 0.74).normalize(),
        glam::DVec3::new(0.2, -0.4, -0.9).normalize(),
    ];
    for n in normals {
        let truth = exact(n);
        let centroid = (of_lights(&first, n) - truth).abs() / truth;
        let mean = later.iter().map(|l| of_lights(l, n)).sum::<f64>() / later.len() as f64;
        let stratified = (mean - truth).abs() / truth;
        eprintln!(
            "normal {n:.2}: centroid frame off by {centroid:.5}, mean of {} frames by \
             {stratified:.5}",
            later.len()
        );
        // A normal facing the dark floor converges slowly (0.6% after 512 frames) but is
        // unbiased; the centroids' error there stays.
        assert!(
            stratified < 0.01f64.max(0.5 * centroid),
            "normal {n}: the mean of the frames is off by {stratified}, the centroids by \
             {centroid}"
        );
    }
}

/// The mean of K frames converges toward the box-filtered image of the whole map: against a
/// render with 4x the lights and plain SSAA 4, the error falls as K grows, and one frame is a
/// plain render.
#[test]
fn the_still_image_converges_as_frames_accumulate() {
    let r = common::renderer();
    let small = |lights, ssaa: u32, shading: &str| Overrides {
        lights: Some(lights),
        ssaa: Some(ssaa),
        ssaa_shading: Some(shading.into()),
        width: Some(64),
        height: Some(64),
        no_glow: true,
        ..Default::default()
    };
    let reference = common::render_job(&r, &common::job("spot_studio.toml", &small(256, 4, "all")));
    let job = common::job("spot_studio.toml", &small(32, 1, "all"));
    let plain = common::render_job(&r, &job);
    let one = common::accumulated(&r, &job, 1);
    assert_eq!(one.rgb, plain.rgb, "--accumulate 1 is a plain frame");
    let errors: Vec<f64> = [1, 4, 16]
        .iter()
        .map(|&k| probelight::metrics::rmse(&common::accumulated(&r, &job, k), &reference).unwrap())
        .collect();
    // RMSE, not relMSE: at 64 x 64 the horns' pixels against the dark studio are lit in some
    // jittered frames and not in others, which relMSE weighs by 1 / 0.01.
    eprintln!("RMSE against 256 lights, SSAA 4 after 1, 4, 16 frames: {errors:?}");
    assert!(
        errors[1] < 0.8 * errors[0] && errors[2] < 0.8 * errors[1],
        "{errors:?}"
    );
}

/// Accumulating frames of a map with a texel near the fp16 limit stays finite.
#[test]
fn accumulation_of_an_extreme_map_stays_finite() {
    let r = common::renderer();
    let dir = common::temp_dir("accumulate-extreme");
    let mut map = probelight::metrics::Image::filled(64, 32, [0.5; 3]);
    map.rgb[10 * 64 + 20] = [6e4; 3];
    probelight::metrics::write_exr(dir.join("map.exr"), &map).unwrap();
    let scene = r#"
[environment]
path = "map.exr"
[[object]]
path = "builtin:spot.glb"
[render]
width = 48
height = 48
lights = 16
ssaa = 2
"#;
    let job = Job::prepare(
        Some(&common::write_scene(&dir, scene)),
        &Overrides::default(),
    )
    .unwrap();
    let image = common::accumulated(&r, &job, 3);
    assert!(image
        .rgb
        .iter()
        .flatten()
        .all(|c| c.is_finite() && *c >= 0.0));
}

/// A finished mean is kept post-processed too (`RunningMean::import_shown`): a frame that
/// changes only the exposure runs tone mapping alone and shows what a frame from scratch at
/// that exposure shows; a glow change post-processes the kept mean again.
#[test]
fn an_exposure_change_tone_maps_the_kept_post_processed_mean() {
    use probelight::frame::{self, ensure_running_mean, FrameCaches, Output};
    use probelight::passes::glow::GlowSettings;
    let r = common::renderer();
    let small = Overrides {
        width: Some(40),
        height: Some(32),
        lights: Some(4),
        ..Default::default()
    };
    let job = common::job("spot_studio.toml", &small);
    let mut settings = job.settings(Output::Ldr).unwrap();
    settings.glow = Some(GlowSettings::default());
    settings.vignette = Some(0.5);
    let mut scene = job.upload(&r, &settings).unwrap();
    let mut mean = None;
    let size = (settings.width, settings.height);
    ensure_running_mean(&r.ctx, &mut mean, 1, size, r.hdr_format).unwrap();
    let mut frames = Vec::new();
    let mut fresh = Vec::new();
    for change in 0..3 {
        match change {
            1 => settings.exposure *= 2.0,
            2 => {
                settings.glow = Some(GlowSettings {
                    strength: 0.3,
                    ..GlowSettings::default()
                })
            }
            _ => {}
        }
        let mut caches = FrameCaches {
            shadows: None,
            mean: mean.as_mut(),
            executor: None,
        };
        frames.push(frame::render_cached(&r, &scene, &settings, &mut caches).unwrap());
        fresh.push(frame::render(&r, &scene, &settings).unwrap());
    }
    scene.destroy(&r.ctx);
    mean.unwrap().destroy(&r.ctx);
    let ran = |f: &frame::RenderedFrame, prefix: &str| {
        (f.timings.passes.iter()).any(|(name, _)| name.starts_with(prefix))
    };
    assert!(ran(&frames[0], "gbuffer") && ran(&frames[0], "glow_composite"));
    for prefix in ["gbuffer", "accumulate", "glow", "vignette"] {
        assert!(
            !ran(&frames[1], prefix),
            "an exposure change ran '{prefix}'"
        );
    }
    assert!(ran(&frames[1], "tonemap"));
    assert!(!ran(&frames[2], "gbuffer") && ran(&frames[2], "glow_composite"));
    for (k, (kept, fresh)) in frames.iter().zip(&fresh).enumerate() {
        let largest = (kept.ldr_rgba.iter().zip(&fresh.ldr_rgba))
            .map(|(a, b)| a.abs_diff(*b))
            .max();
        assert_eq!(largest, Some(0), "frame {k} differs from a fresh one");
    }
    common::assert_no_validation_messages(&r);
}
