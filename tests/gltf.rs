//! Real-world glTF, on small files written here: what a still-frame metallic-roughness
//! renderer does not use is ignored with a warning (animations, also `KHR_animation_pointer`
//! channels without a `node`), `COLOR_0` multiplies the base colour, triangle strips and fans
//! are drawn, and `--model` without a scene frames the model whatever its scale.

mod common;

use std::path::Path;

use glam::Vec3;
use probelight::frame::Output;
use probelight::job::{Job, Overrides};
use probelight::scene::load_gltf;

/// A one-primitive glTF with an embedded buffer: `positions`, optional `colors` (VEC3 float
/// COLOR_0), optional u32 `indices`, drawn as `mode` (4 list, 5 strip, 6 fan); `extra` is
/// spliced into the top-level object (e.g. `"animations":[...]`).
fn write(
    path: &Path,
    positions: &[[f32; 3]],
    colors: Option<&[[f32; 3]]>,
    indices: Option<&[u32]>,
    mode: u32,
    extra: &str,
) {
    let mut bytes = Vec::new();
    let floats = |bytes: &mut Vec<u8>, v: &[[f32; 3]]| {
        for c in v.iter().flatten() {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    };
    floats(&mut bytes, positions);
    let n = positions.len();
    let mut views = vec![format!(
        r#"{{"buffer":0,"byteOffset":0,"byteLength":{}}}"#,
        n * 12
    )];
    let (mut min, mut max) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in positions {
        for c in 0..3 {
            min[c] = min[c].min(p[c]);
            max[c] = max[c].max(p[c]);
        }
    }
    let mut accessors = vec![format!(
        r#"{{"bufferView":0,"componentType":5126,"count":{n},"type":"VEC3","min":{min:?},"max":{max:?}}}"#
    )];
    let mut attributes = r#""POSITION":0"#.to_owned();
    if let Some(colors) = colors {
        let offset = bytes.len();
        floats(&mut bytes, colors);
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{offset},"byteLength":{}}}"#,
            n * 12
        ));
        accessors.push(format!(
            r#"{{"bufferView":{},"componentType":5126,"count":{n},"type":"VEC3"}}"#,
            views.len() - 1
        ));
        attributes += &format!(r#","COLOR_0":{}"#, accessors.len() - 1);
    }
    let mut index_part = String::new();
    if let Some(indices) = indices {
        let offset = bytes.len();
        for i in indices {
            bytes.extend_from_slice(&i.to_le_bytes());
        }
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{offset},"byteLength":{}}}"#,
            indices.len() * 4
        ));
        accessors.push(format!(
            r#"{{"bufferView":{},"componentType":5125,"count":{},"type":"SCALAR"}}"#,
            views.len() - 1,
            indices.len()
        ));
        index_part = format!(r#","indices":{}"#, accessors.len() - 1);
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{{attributes}}}{index_part},"mode":{mode}}}]}}],
"buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}],
"bufferViews":[{}],"accessors":[{}]{extra}}}"#,
        bytes.len(),
        common::base64(&bytes),
        views.join(","),
        accessors.join(",")
    );
    std::fs::write(path, json).unwrap();
}

/// A unit square in the z = 0 plane, facing +z, as four vertices.
const SQUARE: [[f32; 3]; 4] = [
    [-0.5, -0.5, 0.0],
    [0.5, -0.5, 0.0],
    [0.5, 0.5, 0.0],
    [-0.5, 0.5, 0.0],
];

#[test]
fn animations_are_ignored_even_with_channels_without_a_node() {
    let dir = common::temp_dir("gltf-animation");
    let path = dir.join("animated.gltf");
    // KHR_animation_pointer: the target names a JSON pointer instead of a node.
    let animation = r#","extensionsUsed":["KHR_animation_pointer"],"animations":[{"channels":[{"sampler":0,"target":{"path":"pointer","extensions":{"KHR_animation_pointer":{"pointer":"/nodes/0/rotation"}}}}],"samplers":[{"input":0,"output":0}]}]"#;
    write(&path, &SQUARE[..3], None, None, 4, animation);
    let meshes = load_gltf(&path).expect("an animated file loads");
    assert_eq!(meshes.iter().map(|m| m.triangle_count()).sum::<usize>(), 1);
}

#[test]
fn strips_and_fans_become_triangles_facing_the_same_way() {
    let dir = common::temp_dir("gltf-modes");
    // Strip 0 1 3 2 and fan 0 1 2 3 both cover the square with two triangles facing +z.
    for (mode, indices) in [(5, [0u32, 1, 3, 2]), (6, [0, 1, 2, 3])] {
        let path = dir.join(format!("mode{mode}.gltf"));
        write(&path, &SQUARE, None, Some(&indices), mode, "");
        let meshes = load_gltf(&path).unwrap_or_else(|e| panic!("mode {mode}: {e}"));
        let mesh = &meshes[0];
        assert_eq!(mesh.triangle_count(), 2, "mode {mode}");
        for t in mesh.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|k| Vec3::from(mesh.positions[t[k] as usize]));
            assert!(
                (b - a).cross(c - a).z > 0.0,
                "mode {mode}: a triangle faces away"
            );
        }
    }
    // Without indices the vertices themselves are the strip.
    let path = dir.join("strip-unindexed.gltf");
    write(
        &path,
        &[SQUARE[0], SQUARE[1], SQUARE[3], SQUARE[2]],
        None,
        None,
        5,
        "",
    );
    assert_eq!(load_gltf(&path).unwrap()[0].triangle_count(), 2);
    // Lines still draw nothing: an error that says so, not an empty image.
    let path = dir.join("lines.gltf");
    write(&path, &SQUARE, None, None, 1, "");
    let err = load_gltf(&path).unwrap_err().to_string();
    assert!(err.contains("no triangles"), "{err}");
}

#[test]
fn vertex_colours_multiply_the_base_colour() {
    let dir = common::temp_dir("gltf-colors");
    let path = dir.join("red.gltf");
    let red = [[1.0, 0.05, 0.05]; 4];
    write(&path, &SQUARE, Some(&red), Some(&[0, 1, 2, 0, 2, 3]), 4, "");
    let meshes = load_gltf(&path).unwrap();
    assert_eq!(meshes[0].colors, red.to_vec());
    // Rendered alone in front of the camera: the square is red, not the default grey.
    let model = path.display().to_string();
    let scene = common::write_scene(
        &dir,
        &format!(
            r#"[environment]
path = "builtin:studio.exr"
[camera]
position = [0.0, 0.0, 1.2]
target = [0.0, 0.0, 0.0]
[[object]]
path = "{model}"
[render]
width = 16
height = 16
lights = 8
glow = false
"#
        ),
    );
    let job = Job::prepare(Some(&scene), &Overrides::default()).expect("scene");
    let r = common::renderer();
    let image = common::render_job(&r, &job);
    let [red, green, _] = common::mean(&image);
    assert!(red > 5.0 * green, "mean red {red}, green {green}");
    common::assert_no_validation_messages(&r);
}

#[test]
fn a_model_alone_is_framed_whatever_its_size() {
    let dir = common::temp_dir("gltf-framing");
    // A 100-unit square far from the origin, as real files come.
    let big: Vec<[f32; 3]> = SQUARE
        .iter()
        .map(|p| [p[0] * 100.0 + 500.0, p[1] * 100.0 + 80.0, p[2] - 300.0])
        .collect();
    let path = dir.join("big.gltf");
    write(&path, &big, None, Some(&[0, 1, 2, 0, 2, 3]), 4, "");
    let overrides = Overrides {
        models: vec![path],
        ..Default::default()
    };
    let job = Job::prepare(None, &overrides).expect("a model alone");
    let settings = job.settings(Output::Ldr).unwrap();
    let view_proj = job.view_projection(&settings);
    let bounds = job.scene.object_bounds();
    assert!((job.scene.camera.target - bounds.center()).length() < 1e-3);
    for corner in bounds.corners() {
        let p = view_proj.project_point3(corner);
        assert!(
            p.x.abs() <= 1.0 && p.y.abs() <= 1.0 && (0.0..=1.0).contains(&p.z),
            "corner {corner} projects to {p}: off screen"
        );
    }
    // The ground lies under the model and reaches well past it.
    let ground = job
        .scene
        .meshes
        .iter()
        .find(|m| m.is_ground)
        .expect("ground");
    assert!((ground.bounds.min.y - bounds.min.y).abs() < 1e-3);
    assert!(ground.bounds.max.x - ground.bounds.min.x > 10.0 * (bounds.max.x - bounds.min.x));
}
