//! The white furnace: a white Lambertian convex object under a constant environment of
//! radiance 1 renders as 1.0 everywhere, shadows on (a convex object never shadows a point from
//! a light that faces it, so this also catches shadow acne).

mod common;

use std::fmt::Write as _;
use std::path::Path;

use probelight::env::EnvMap;
use probelight::job::Overrides;

/// Writes a UV sphere of `radius` at `center` as a self-contained `.gltf` (base64 buffer).
pub fn write_sphere_gltf(path: &Path, radius: f32, center: [f32; 3], rings: u32, segments: u32) {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = 2.0 * std::f32::consts::PI * s as f32 / segments as f32;
            let n = [theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin()];
            normals.push(n);
            positions.push([center[0] + radius * n[0], center[1] + radius * n[1], center[2] + radius * n[2]]);
        }
    }
    let mut indices = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let a = r * (segments + 1) + s;
            let b = a + segments + 1;
            indices.extend_from_slice(&[a, a + 1, b, b, a + 1, b + 1]);
        }
    }
    let mut bytes = Vec::new();
    for p in positions.iter().chain(&normals) {
        for v in p {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    for i in &indices {
        bytes.extend_from_slice(&i.to_le_bytes());
    }
    let n = positions.len();
    let (min, max) = (
        [center[0] - radius, center[1] - radius, center[2] - radius],
        [center[0] + radius, center[1] + radius, center[2] + radius],
    );
    let mut json = String::new();
    write!(
        json,
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}},"indices":2}}]}}],
"buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{data}"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{pl}}},{{"buffer":0,"byteOffset":{pl},"byteLength":{pl}}},{{"buffer":0,"byteOffset":{io},"byteLength":{il}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":{n},"type":"VEC3","min":{min:?},"max":{max:?}}},
{{"bufferView":1,"componentType":5126,"count":{n},"type":"VEC3"}},
{{"bufferView":2,"componentType":5125,"count":{ic},"type":"SCALAR"}}]}}"#,
        len = bytes.len(),
        data = base64(&bytes),
        pl = n * 12,
        io = n * 24,
        il = indices.len() * 4,
        ic = indices.len(),
    )
    .unwrap();
    std::fs::write(path, json).unwrap();
}

fn base64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let v = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(T[(v >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[test]
fn white_furnace() {
    let dir = std::env::temp_dir().join(format!("probelight-furnace-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    write_sphere_gltf(&dir.join("sphere.gltf"), 0.5, [0.0, 0.5, 0.0], 48, 96);
    EnvMap::constant(128, 64, [1.0; 3]).write_exr(&dir.join("white.exr")).unwrap();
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
    let job = probelight::job::Job::prepare(Some(&dir.join("furnace.toml")), &Overrides::default()).unwrap();
    let image = common::render_job(&r, &job);
    // Every pixel is either the background (exactly 1) or the sphere (1 within 1%).
    let worst = image.rgb.iter().flatten().map(|v| (v - 1.0).abs()).fold(0.0f32, f32::max);
    assert!(worst <= 0.01, "white furnace: worst pixel differs from 1 by {worst}");
}
