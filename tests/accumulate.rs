//! Progressive refinement (`render --accumulate K`): the light sets of later frames stand for
//! the same map as the first, and the mean of K frames converges toward the reference.

mod common;

use probelight::accumulate::light_set;
use probelight::job::{Job, Overrides};

fn brightest(lights: &[probelight::env::Light]) -> glam::Vec3 {
    lights
        .iter()
        .max_by(|a, b| a.rgb[1].total_cmp(&b.rgb[1]))
        .expect("lights")
        .dir
}

#[test]
fn every_frame_lights_the_same_map() {
    let job = Job::prepare(None, &Overrides::default()).expect("the built-in scene");
    let first = light_set(&job, 0);
    assert_eq!(first, job.lights.lights);
    let total = |lights: &[probelight::env::Light]| -> f64 {
        lights.iter().map(|l| f64::from(l.rgb[1])).sum()
    };
    // Irradiance of an upward surface from each light set: the same map, so the same value.
    let upward = |lights: &[probelight::env::Light]| -> f64 {
        lights
            .iter()
            .map(|l| f64::from(l.rgb[1]) * f64::from(l.dir.y.max(0.0)))
            .sum()
    };
    for k in 1..6 {
        let lights = light_set(&job, k);
        assert_ne!(lights, first, "frame {k} has a new light set");
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-12);
        assert!(
            rel(total(&lights), total(&first)) < 1e-3,
            "frame {k}: energy"
        );
        assert!(
            rel(upward(&lights), upward(&first)) < 0.02,
            "frame {k}: upward irradiance"
        );
        // The studio's brightest softbox stays where it is.
        let angle = brightest(&lights).angle_between(brightest(&first));
        assert!(
            angle < 0.15,
            "frame {k}: brightest light moved by {angle} rad"
        );
    }
}

fn accumulated(
    renderer: &probelight::renderer::Renderer,
    job: &Job,
    frames: u32,
) -> probelight::metrics::Image {
    let settings = job.settings(probelight::frame::Output::Hdr).unwrap();
    let frame =
        probelight::accumulate::render_accumulated(renderer, job, &settings, frames, |_| {})
            .expect("accumulated render");
    common::assert_no_validation_messages(renderer);
    probelight::metrics::Image {
        width: frame.width as usize,
        height: frame.height as usize,
        rgb: frame.hdr_rgb,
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
    let one = accumulated(&r, &job, 1);
    assert_eq!(one.rgb, plain.rgb, "--accumulate 1 is a plain frame");
    let errors: Vec<f64> = [1, 4, 16]
        .iter()
        .map(|&k| probelight::metrics::rmse(&accumulated(&r, &job, k), &reference).unwrap())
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
    let image = accumulated(&r, &job, 3);
    assert!(image
        .rgb
        .iter()
        .flatten()
        .all(|c| c.is_finite() && *c >= 0.0));
}
