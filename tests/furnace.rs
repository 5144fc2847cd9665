//! The white furnace: a white Lambertian convex object under a constant environment of
//! radiance 1 renders as 1.0 everywhere, shadows on (a convex object never shadows a point from
//! a light that faces it, so this also catches shadow acne). With a shadow map per light it
//! holds within 1%; with maps shared by clusters of lights (the default beyond 32 lights) a
//! cluster's map sees the sphere shadow itself near the terminator of the cluster's mean
//! direction, where some of its lights still shine: 2.5% (measured 2.0% at 256 lights, 32 maps).

mod common;

use probelight::env::EnvMap;
use probelight::job::Overrides;

#[test]
fn white_furnace() {
    let dir = common::temp_dir("furnace");
    common::write_sphere_gltf(&dir.join("sphere.gltf"), 0.5, [0.0, 0.5, 0.0], 48, 96);
    EnvMap::constant(128, 64, [1.0; 3])
        .write_exr(&dir.join("white.exr"))
        .unwrap();
    std::fs::write(
        dir.join("furnace.toml"),
        r#"
[environment]
path = "white.exr"
[camera]
position = [0.0, 0.5, 2.0]
target = [0.0, 0.5, 0.0]
fov_y_deg = 40.0
[[object]]
path = "sphere.gltf"
[object.material]
base_color = [1.0, 1.0, 1.0]
roughness = 1.0
metallic = 0.0
specular = 0.0
[ground]
enabled = false
[render]
width = 96
height = 96
lights = 256
method = "median-cut"
glow = false
shadows = true
"#,
    )
    .unwrap();
    let r = common::renderer();
    for (shadow_maps, tolerance) in [(Some(256), 0.01), (None, 0.025)] {
        let overrides = Overrides {
            shadow_maps,
            ..Default::default()
        };
        let job =
            probelight::job::Job::prepare(Some(&dir.join("furnace.toml")), &overrides).unwrap();
        let image = common::render_job(&r, &job);
        // Every pixel is either the background (exactly 1) or the sphere (1 within tolerance).
        let worst = image
            .rgb
            .iter()
            .flatten()
            .map(|v| (v - 1.0).abs())
            .fold(0.0f32, f32::max);
        eprintln!("shadow maps {shadow_maps:?}: worst pixel off by {worst}");
        assert!(
            worst <= tolerance,
            "white furnace (shadow maps {shadow_maps:?}): worst pixel differs from 1 by {worst}"
        );
    }
}
