//! Shared helpers of the GPU tests: a validated renderer on lavapipe, rendering a scene to a
//! linear image, and golden-image comparison.
#![allow(dead_code)] // each test binary uses a different part of this module

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Once;

use probelight::frame::{self, Output};
use probelight::job::{Job, Overrides};
use probelight::metrics::{read_exr, write_exr, Image};
use probelight::renderer::{Renderer, DEFAULT_HDR_FORMAT};
use probelight::vk::ContextOptions;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn scene_path(name: &str) -> PathBuf {
    repo().join("tests/scenes").join(name)
}

/// The shared assets folder next to the repository, if present.
pub fn shared_assets() -> Option<PathBuf> {
    let dir = repo().join("../shared/assets");
    dir.is_dir().then_some(dir)
}

static LAVAPIPE: Once = Once::new();

/// Settings that make llvmpipe's results reproducible; set before the first Vulkan instance.
fn fix_llvmpipe() {
    LAVAPIPE.call_once(|| {
        // SAFETY: set once, before any thread of ours reads the environment.
        std::env::set_var("LP_NUM_THREADS", "2");
        let _ = env_logger::builder().is_test(true).try_init();
    });
}

/// A renderer with the validation layer (and synchronization validation) on.
pub fn renderer() -> Renderer {
    fix_llvmpipe();
    let options = ContextOptions {
        validation: true,
        sync_validation: true,
        device: std::env::var("PROBELIGHT_DEVICE").ok(),
        surface_extensions: Vec::new(),
    };
    Renderer::new(&options, DEFAULT_HDR_FORMAT)
        .expect("a Vulkan 1.3 device with the validation layer (run tools/setup.sh)")
}

/// Fails the test if the validation layer reported anything.
pub fn assert_no_validation_messages(renderer: &Renderer) {
    assert_eq!(
        renderer.ctx.validation_errors(),
        0,
        "the validation layer reported messages (see the log)"
    );
}

/// Renders `job` to its linear HDR image with `renderer`.
pub fn render_job(renderer: &Renderer, job: &Job) -> Image {
    let settings = job.settings(Output::Hdr).expect("settings");
    render_with(renderer, job, &settings)
}

/// The mean of `frames` still frames of `job` (`render --accumulate`), its linear HDR image;
/// the validation layer must stay silent.
pub fn accumulated(renderer: &Renderer, job: &Job, frames: u32) -> Image {
    accumulated_as(
        renderer,
        job,
        probelight::accumulate::Frames::Exactly(frames),
    )
    .0
}

/// The mean of `job`'s still frames as `frames` says, its linear HDR image and how many frames
/// it took; the validation layer must stay silent.
pub fn accumulated_as(
    renderer: &Renderer,
    job: &Job,
    frames: probelight::accumulate::Frames,
) -> (Image, usize) {
    let settings = job.settings(Output::Hdr).expect("settings");
    let accumulated = probelight::accumulate::render_accumulated(
        renderer,
        job,
        &settings,
        (frames, false),
        |_| {},
    )
    .expect("accumulated render");
    assert_no_validation_messages(renderer);
    let frame = accumulated.mean;
    let image = Image {
        width: frame.width as usize,
        height: frame.height as usize,
        rgb: frame.hdr_rgb,
    };
    (image, accumulated.frames.len())
}

pub fn render_with(renderer: &Renderer, job: &Job, settings: &frame::FrameSettings) -> Image {
    let mut scene = job.upload(renderer, settings).expect("upload");
    let frame = frame::render(renderer, &scene, settings);
    scene.destroy(&renderer.ctx);
    let frame = frame.expect("render");
    assert_no_validation_messages(renderer);
    Image {
        width: frame.width as usize,
        height: frame.height as usize,
        rgb: frame.hdr_rgb,
    }
}

/// A temporary folder of this test process for the files of test `name` (tests of one binary
/// run in parallel threads, so each uses its own name).
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("probelight-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    dir
}

/// Writes `toml` as `scene.toml` in `dir`; returns its path.
pub fn write_scene(dir: &std::path::Path, toml: &str) -> PathBuf {
    let path = dir.join("scene.toml");
    std::fs::write(&path, toml).expect("write the scene file");
    path
}

/// Loads a scene from `tests/scenes/` with overrides.
pub fn job(scene: &str, overrides: &Overrides) -> Job {
    Job::prepare(Some(&scene_path(scene)), overrides).expect("scene loads")
}

/// Per-pixel tolerance of golden comparisons: |x - r| <= abs + rel * |r| per channel.
#[derive(Clone, Copy, Debug)]
pub struct Tolerance {
    pub abs: f32,
    pub rel: f32,
    /// Fraction of pixels allowed outside the tolerance.
    pub max_bad_fraction: f64,
}

pub const GOLDEN: Tolerance = Tolerance {
    abs: 2e-3,
    rel: 1e-2,
    max_bad_fraction: 1e-3,
};

/// Counts the pixels of `x` outside `tol` of `r`; also returns a difference image.
pub fn bad_pixels(x: &Image, r: &Image, tol: Tolerance) -> (usize, Image) {
    assert_eq!(
        (x.width, x.height),
        (r.width, r.height),
        "image sizes differ"
    );
    let mut diff = Image {
        width: x.width,
        height: x.height,
        rgb: Vec::with_capacity(x.rgb.len()),
    };
    let mut bad = 0;
    for (a, b) in x.rgb.iter().zip(&r.rgb) {
        let d = [
            (a[0] - b[0]).abs(),
            (a[1] - b[1]).abs(),
            (a[2] - b[2]).abs(),
        ];
        if (0..3).any(|c| d[c].is_nan() || d[c] > tol.abs + tol.rel * b[c].abs()) {
            bad += 1;
        }
        diff.rgb.push(d);
    }
    (bad, diff)
}

/// Compares `image` with `tests/golden/NAME.exr`. `PROBELIGHT_BLESS=1` rewrites the reference;
/// a missing reference is written locally but fails under CI. On failure the actual and the
/// difference image are written under `target/golden/`.
pub fn assert_golden(name: &str, image: &Image, tol: Tolerance) {
    let golden = repo().join("tests/golden").join(format!("{name}.exr"));
    let bless = std::env::var("PROBELIGHT_BLESS").is_ok_and(|v| v == "1");
    assert!(
        image.rgb.iter().flatten().all(|v| v.is_finite()),
        "{name}: the render has non-finite pixels"
    );
    if bless || !golden.exists() {
        assert!(
            bless || std::env::var("CI").is_err(),
            "{name}: no golden image {} (bless locally with PROBELIGHT_BLESS=1)",
            golden.display()
        );
        write_exr(&golden, image).expect("write golden");
        eprintln!("{name}: wrote golden image {}", golden.display());
        return;
    }
    let reference = read_exr(&golden).expect("read golden");
    let (bad, diff) = bad_pixels(image, &reference, tol);
    let allowed = (tol.max_bad_fraction * image.rgb.len() as f64).floor() as usize;
    if bad > allowed {
        let out = repo().join("target/golden");
        std::fs::create_dir_all(&out).expect("target/golden");
        let actual = out.join(format!("{name}.actual.exr"));
        let diff_path = out.join(format!("{name}.diff.exr"));
        write_exr(&actual, image).expect("write actual");
        write_exr(&diff_path, &diff).expect("write diff");
        panic!(
            "{name}: {bad} of {} pixels differ from {} beyond {tol:?} (allowed {allowed}); actual: {}, difference: {}",
            image.rgb.len(),
            golden.display(),
            actual.display(),
            diff_path.display()
        );
    }
}

pub fn mean(image: &Image) -> [f64; 3] {
    let mut s = [0.0; 3];
    for p in &image.rgb {
        for c in 0..3 {
            s[c] += p[c] as f64;
        }
    }
    s.map(|v| v / image.rgb.len() as f64)
}

/// Writes the white furnace's files into `dir`: `sphere.gltf`, a sphere of `radius` centred
/// at height `center_y` (48 x 96 quads), and `white.exr`, a constant map of radiance 1.
pub fn write_sphere_under_white_map(dir: &Path, radius: f32, center_y: f32) {
    write_sphere_gltf(
        &dir.join("sphere.gltf"),
        radius,
        [0.0, center_y, 0.0],
        48,
        96,
    );
    probelight::env::EnvMap::constant(128, 64, [1.0; 3])
        .write_exr(&dir.join("white.exr"))
        .expect("white.exr");
}

/// A UV sphere of `radius` at `center` with `rings` x `segments` quads: positions, smooth
/// (analytic) normals and triangle indices.
pub type SphereMesh = (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<u32>);
pub fn sphere_mesh(radius: f32, center: [f32; 3], rings: u32, segments: u32) -> SphereMesh {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = 2.0 * std::f32::consts::PI * s as f32 / segments as f32;
            let n = [
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ];
            normals.push(n);
            positions.push([
                center[0] + radius * n[0],
                center[1] + radius * n[1],
                center[2] + radius * n[2],
            ]);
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
    (positions, normals, indices)
}

/// Writes a UV sphere of `radius` at `center` as a self-contained `.gltf` (base64 buffer).
pub fn write_sphere_gltf(path: &Path, radius: f32, center: [f32; 3], rings: u32, segments: u32) {
    let (positions, normals, indices) = sphere_mesh(radius, center, rings, segments);
    write_gltf(path, &positions, &normals, &indices);
}

/// Writes a triangle mesh (positions, normals, u32 indices) as a self-contained `.gltf`.
pub fn write_gltf(path: &Path, positions: &[[f32; 3]], normals: &[[f32; 3]], indices: &[u32]) {
    let mut bytes = Vec::new();
    for p in positions.iter().chain(normals) {
        for v in p {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    for i in indices {
        bytes.extend_from_slice(&i.to_le_bytes());
    }
    let n = positions.len();
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for p in positions {
        for c in 0..3 {
            min[c] = min[c].min(p[c]);
            max[c] = max[c].max(p[c]);
        }
    }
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

pub fn base64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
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

/// A test's inputs are missing (the shared assets, a system tool): under CI (`CI` set) that is
/// a failure, never a pass by skipping; elsewhere the test says what it skipped.
pub fn missing_input(what: &str) {
    if std::env::var_os("CI").is_some_and(|v| !v.is_empty()) {
        panic!("{what}: missing under CI, where every test's inputs must be present");
    }
    eprintln!("skipped: {what}");
}
