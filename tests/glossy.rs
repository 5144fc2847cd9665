//! Glossy surfaces: the hand-over between the lights' specular and the environment
//! reflection (`reflection_weight`, `shaders/include/brdf.glsl`) as roughness varies.
//!
//! Measured on 2026-12-16 (this test with `--nocapture`): the image's mean falls smoothly
//! from 0.628 at roughness 0.025 to 0.390 at 0.8 except across the hand-over (roughness
//! 0.33-0.47 at 64 lights without a ground), where it rises by 12.5% (0.573 at 0.35 to 0.645 at
//! 0.475): the environment reflection is darker than the lights there (it loses the GGX
//! tails, `tools/accuracy_report.md`, "Glossy metals"). On 2026-12-17, after the lights got a
//! spread and the chain its tails from more texels, the largest rise was 14.3%. That is a
//! seam, which issue 12 asks to remove; until then this test guards against it growing (at
//! most 20%).
//!
//! And a mirror over the ground: what the ground hides from each point is black.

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
        "the roughness ramp rises by {:.1}% (measured 14.3%)",
        100.0 * rise
    );
}

/// A mirror shows no sky where the ground hides it. A mirror sphere (radius 0.5, centred 1 m
/// over a 20 m ground) under a constant map of radiance 1: a direct-lighting renderer counts
/// no light the ground reflects, so each pixel whose mirror ray meets the ground's square is
/// black, and one whose mirror ray rises is 1 (F0 = 1). The prefiltered environment keeps the
/// band under the horizon that some point of the objects sees past the ground's edge (9
/// degrees here); until 2026-12-17 every point of the sphere showed that band (measured: the
/// 776 pixels of the first kind had a mean of 0.048, now 0.0000; the 780 of the second 0.972).
#[test]
fn a_mirror_shows_no_sky_where_the_ground_hides_it() {
    let dir = common::temp_dir("mirror-over-ground");
    let (radius, centre_y, size) = (0.5f32, 1.0f32, 64usize);
    common::write_sphere_under_white_map(&dir, radius, centre_y);
    let camera = glam::Vec3::new(0.0, centre_y, 2.5);
    let fov_y_deg = 30.0f32;
    let scene = common::write_scene(
        &dir,
        &format!(
            r#"
[environment]
path = "white.exr"
[camera]
position = [{}, {}, {}]
target = [0.0, {centre_y}, 0.0]
fov_y_deg = {fov_y_deg}
[[object]]
path = "sphere.gltf"
[object.material]
base_color = [1.0, 1.0, 1.0]
roughness = 0.05
metallic = 1.0
[ground]
enabled = true
height = 0.0
size = 20.0
[render]
width = {size}
height = {size}
lights = 64
glow = false
shadows = false
"#,
            camera.x, camera.y, camera.z
        ),
    );
    let job = Job::prepare(Some(&scene), &Overrides::default()).unwrap();
    let image = common::render_job(&common::renderer(), &job);

    // Each pixel's mirror ray, traced here: the camera looks down -z, row 0 at the top.
    let centre = glam::Vec3::new(0.0, centre_y, 0.0);
    let tan_half = (fov_y_deg.to_radians() / 2.0).tan();
    let (mut hidden, mut sky) = (Vec::new(), Vec::new());
    for y in 0..size {
        for x in 0..size {
            let ndc_x = 2.0 * (x as f32 + 0.5) / size as f32 - 1.0;
            let ndc_y = 1.0 - 2.0 * (y as f32 + 0.5) / size as f32;
            let d = glam::Vec3::new(ndc_x * tan_half, ndc_y * tan_half, -1.0).normalize();
            // Ray and sphere: |camera + t d - centre| = radius.
            let oc = camera - centre;
            let b = oc.dot(d);
            let disc = b * b - (oc.length_squared() - radius * radius);
            if disc <= 0.0 {
                continue;
            }
            let p = camera + d * (-b - disc.sqrt());
            let n = (p - centre).normalize();
            if n.dot(-d) < 0.3 {
                continue; // near the silhouette
            }
            let r = d - 2.0 * d.dot(n) * n;
            let luminance = probelight::env::luminance(image.rgb[y * size + x]);
            if r.y < 0.0 {
                let hit = p + r * (p.y / -r.y);
                if hit.x.abs() < 9.0 && hit.z.abs() < 9.0 {
                    hidden.push(luminance);
                }
            } else if r.y > 0.1 {
                sky.push(luminance);
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!(
        "mirror ray meets the ground: {} pixels, mean {:.4}; rises: {} pixels, mean {:.4}",
        hidden.len(),
        mean(&hidden),
        sky.len(),
        mean(&sky)
    );
    assert!(
        hidden.len() > 50 && sky.len() > 50,
        "{} / {}",
        hidden.len(),
        sky.len()
    );
    assert!(
        mean(&hidden) < 0.02,
        "the ground's side shows {:.4}",
        mean(&hidden)
    );
    assert!(mean(&sky) > 0.9, "the sky's side shows {:.4}", mean(&sky));
}

/// The window's reflection and facet switches rewrite the frame data alone
/// (`SceneGpu::set_switches`): the shadow maps' generation stays, and the frame is the one of
/// a scene uploaded with the switches set that way (on a metal that reflects the environment
/// at 4 lights, so that the light batch's variant changes too).
#[test]
fn the_switches_keep_the_shadow_maps_and_match_a_fresh_upload() {
    use probelight::frame::{self, Output};
    let r = common::renderer();
    let small = Overrides {
        width: Some(48),
        height: Some(48),
        lights: Some(4),
        ..Default::default()
    };
    let mut job = common::job("spot_metal.toml", &small);
    let settings = job.settings(Output::Hdr).unwrap();
    let mut scene = job.upload(&r, &settings).unwrap();
    let generation = scene.shadow_generation;
    assert!(
        scene.bindings(&r).reflection_shadows,
        "the metal reflects at 4 lights"
    );
    let before = frame::render(&r, &scene, &settings).unwrap();
    scene.set_switches(false, false);
    assert_eq!(scene.shadow_generation, generation, "the maps stay");
    assert!(!scene.bindings(&r).reflection_shadows);
    let switched = frame::render(&r, &scene, &settings);
    scene.destroy(&r.ctx);
    let switched = switched.unwrap();
    job.scene.file.render.reflection = false;
    job.scene.file.render.facet_shadows = false;
    let fresh = common::render_with(&r, &job, &settings);
    assert_eq!(switched.hdr_rgb, fresh.rgb);
    assert_ne!(
        switched.hdr_rgb, before.hdr_rgb,
        "the switches change the image"
    );
    common::assert_no_validation_messages(&r);
}

/// The G-buffer computes the environment reflection only for the draws that take part of it
/// (`MeshDraw::reflects_environment`, `REFLECTS` in `gbuffer.frag`): at 4 lights the rough
/// metal does and the diffuse ground under it does not; with the reflection switched off,
/// neither. The images of both variants are checked against the references by the accuracy
/// gates (the chrome, silver and metal scenes reflect, the others do not).
#[test]
fn only_the_draws_that_reflect_compute_the_reflection() {
    use probelight::frame::Output;
    let r = common::renderer();
    let small = Overrides {
        width: Some(32),
        height: Some(32),
        lights: Some(4),
        ..Default::default()
    };
    // The metal scene with a ground.
    let metal = std::fs::read_to_string(common::scene_path("spot_metal.toml")).unwrap();
    let assets = format!("{}/", common::repo().join("assets").display());
    let grounded = metal
        .replace("enabled = false", "enabled = true")
        .replace("../../assets/", &assets);
    let dir = common::temp_dir("metal-grounded");
    let job = Job::prepare(Some(&common::write_scene(&dir, &grounded)), &small).unwrap();
    let settings = job.settings(Output::Hdr).unwrap();
    let mut scene = job.upload(&r, &settings).unwrap();
    let reflecting = |scene: &probelight::renderer::SceneGpu| {
        let flags = scene.draws.iter().map(|d| d.reflects_environment);
        (flags.clone().filter(|&f| f).count(), flags.count())
    };
    assert_eq!(
        reflecting(&scene),
        (1, 2),
        "the metal reflects, the ground does not"
    );
    scene.set_switches(false, true);
    assert_eq!(
        reflecting(&scene),
        (0, 2),
        "nothing reflects with the switch off"
    );
    scene.destroy(&r.ctx);
    common::assert_no_validation_messages(&r);
}
