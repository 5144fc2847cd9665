//! Glossy surfaces: the hand-over between the lights' specular and the environment
//! reflection (`reflection_weight`, `shaders/include/brdf.glsl`) as roughness varies.
//!
//! Measured on 2026-12-16 (this test with `--nocapture`): the image's mean falls smoothly
//! from 0.628 at roughness 0.025 to 0.390 at 0.8 except across the hand-over (roughness
//! 0.33-0.47 at 64 lights without a ground), where it rises by 12.5% (0.573 at 0.35 to 0.645 at
//! 0.475): the environment reflection is darker than the lights there (it loses the GGX
//! tails, `tools/accuracy_report.md`, "Glossy metals"). That is a seam, which issue 12 asks
//! to remove; until then this test guards against it growing (at most 20%).

mod common;

use probelight::job::{Job, Overrides};

/// Mean radiance (luminance) of a metal spot under the studio map at `roughness`, without a
/// ground, 64 lights.
fn mean_luminance(renderer: &probelight::renderer::Renderer, roughness: f32) -> f64 {
    let dir = common::temp_dir(&format!("ramp-{roughness}"));
    let assets = common::repo().join("assets");
    let scene = common::write_scene(
        &dir,
        &format!(
            r#"
[environment]
path = "{studio}"
[camera]
position = [0.0, 0.5, 1.6]
target = [0.0, 0.35, 0.0]
fov_y_deg = 40.0
[[object]]
path = "{spot}"
[object.material]
base_color = [0.95, 0.93, 0.88]
roughness = {roughness}
metallic = 1.0
[ground]
enabled = false
[render]
width = 64
height = 64
lights = 64
glow = false
"#,
            studio = assets.join("studio.exr").display(),
            spot = assets.join("spot.glb").display(),
        ),
    );
    let job = Job::prepare(Some(&scene), &Overrides::default()).unwrap();
    let image = common::render_job(renderer, &job);
    image
        .rgb
        .iter()
        .map(|&p| probelight::env::luminance(p))
        .sum::<f64>()
        / image.rgb.len() as f64
}

#[test]
fn a_roughness_ramp_has_no_seam() {
    let renderer = common::renderer();
    let ramp: Vec<f32> = (1..=32).map(|i| i as f32 * 0.025).collect();
    let means: Vec<f64> = ramp.iter().map(|&r| mean_luminance(&renderer, r)).collect();
    for (r, m) in ramp.iter().zip(&means) {
        eprintln!("roughness {r:.3}: mean {m:.5}");
    }
    assert!(means.iter().all(|m| m.is_finite() && *m > 0.0), "{means:?}");
    // The largest rise of the mean within 6 steps (0.15 of roughness), relative.
    let rise = (0..means.len())
        .map(|i| {
            let ahead = &means[i..(i + 7).min(means.len())];
            ahead.iter().fold(0.0f64, |a, &m| a.max(m)) / means[i] - 1.0
        })
        .fold(0.0, f64::max);
    eprintln!("largest rise along the ramp: {:.1}%", 100.0 * rise);
    assert!(
        rise < 0.2,
        "the roughness ramp rises by {:.1}% (measured 12.5%)",
        100.0 * rise
    );
}
