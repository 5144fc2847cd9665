//! The white furnace: a white Lambertian convex object under a constant environment of
//! radiance 1 renders as 1.0 everywhere, shadows on (a convex object never shadows a point from
//! a light that faces it, so this also catches shadow acne). With a shadow map per light it
//! holds within 1%; with maps shared by clusters of lights (the default beyond 32 lights) a
//! cluster's map sees the sphere shadow itself near the terminator of the cluster's mean
//! direction, where some of its lights still shine: 2.5% (measured 2.0% at 256 lights, 32 maps).

mod common;

use probelight::job::Overrides;

/// Renders a white sphere of radius 0.5 centred at height `center_y` under a constant map of
/// radiance 1, with `ground` (a TOML `[ground]` table, or none) and `shadow_maps`, and returns
/// the worst pixel's distance from 1.
fn furnace_worst_pixel(name: &str, center_y: f32, ground: &str, shadow_maps: Option<u32>) -> f32 {
    let dir = common::temp_dir(name);
    common::write_sphere_under_white_map(&dir, 0.5, center_y);
    let scene = common::write_scene(
        &dir,
        &format!(
            r#"
[environment]
path = "white.exr"
[camera]
position = [0.0, {center_y}, 2.0]
target = [0.0, {center_y}, 0.0]
fov_y_deg = 40.0
[[object]]
path = "sphere.gltf"
[object.material]
base_color = [1.0, 1.0, 1.0]
roughness = 1.0
metallic = 0.0
specular = 0.0
{ground}
[render]
width = 96
height = 96
lights = 256
method = "median-cut"
glow = false
shadows = true
"#
        ),
    );
    let overrides = Overrides {
        shadow_maps,
        ..Default::default()
    };
    let job = probelight::job::Job::prepare(Some(&scene), &overrides).unwrap();
    let image = common::render_job(&common::renderer(), &job);
    // Every pixel is either the background (exactly 1) or the sphere (1 within tolerance).
    image
        .rgb
        .iter()
        .flatten()
        .map(|v| (v - 1.0).abs())
        .fold(0.0f32, f32::max)
}

#[test]
fn white_furnace() {
    for (shadow_maps, tolerance) in [(Some(256), 0.01), (None, 0.025)] {
        let worst = furnace_worst_pixel("furnace", 0.5, "[ground]\nenabled = false", shadow_maps);
        eprintln!("shadow maps {shadow_maps:?}: worst pixel off by {worst}");
        assert!(
            worst <= tolerance,
            "white furnace (shadow maps {shadow_maps:?}): worst pixel differs from 1 by {worst}"
        );
    }
}

/// A ground reaches only as far as its square: the sphere floats over a ground far smaller
/// than itself, so it sees the whole lower hemisphere past the ground's edge (the lights are
/// placed there too, `Scene::horizon_band`) and still renders white. With the ground taken as
/// an infinite plane, or the lights kept to the upper hemisphere, its lower half would be dark.
/// The ground hides a light whole or not at all: straight above it a light near the nadir
/// (4 pi / 256 sr, 1.6% of the irradiance) is lost, hence 2% (measured 1.1%).
#[test]
fn white_furnace_over_a_ground_smaller_than_the_object() {
    let ground = "[ground]\nheight = 0.0\nsize = 0.05";
    for (shadow_maps, tolerance) in [(Some(256), 0.02), (None, 0.03)] {
        let worst = furnace_worst_pixel("furnace-small-ground", 1.0, ground, shadow_maps);
        eprintln!("small ground, shadow maps {shadow_maps:?}: worst pixel off by {worst}");
        assert!(
            worst <= tolerance,
            "white furnace over a small ground (shadow maps {shadow_maps:?}): worst pixel \
             differs from 1 by {worst}"
        );
    }
}
