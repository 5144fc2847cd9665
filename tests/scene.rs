//! Scene module: the scene file, glTF loading, the camera, and bad input of every kind.
//! No GPU needed. Broken files are made in a temporary directory by each test.

mod common;

use std::path::{Path, PathBuf};

use glam::{Vec3, Vec4Swizzles};
use probelight::scene::*;

const MANIFEST_DIR: &str = env!("CARGO_MANIFEST_DIR");

fn repo_asset(name: &str) -> PathBuf {
    Path::new(MANIFEST_DIR).join("assets").join(name)
}

/// A directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> TempDir {
        let dir =
            std::env::temp_dir().join(format!("probelight-scene-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, contents).unwrap();
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Asserts the error's message is one line and contains every `needle`.
fn assert_error(error: SceneError, needles: &[&str]) {
    let message = error.to_string();
    eprintln!("{message}");
    assert!(!message.contains('\n'), "multi-line error: {message}");
    for needle in needles {
        assert!(
            message.contains(needle),
            "error {message:?} does not mention {needle:?}"
        );
    }
}

fn parse(text: &str) -> Result<SceneFile, SceneError> {
    SceneFile::parse(text, Path::new("test.toml"))
}

// ---------------------------------------------------------------------------------------------
// A small glTF writer for test models.

/// Binary data, buffer views and accessors of a model under construction.
#[derive(Default)]
struct GltfWriter {
    bin: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
}

impl GltfWriter {
    fn push_view(&mut self, bytes: &[u8]) -> usize {
        pad_to_4(&mut self.bin, 0);
        self.views.push(format!(
            r#"{{"buffer":0,"byteOffset":{},"byteLength":{}}}"#,
            self.bin.len(),
            bytes.len()
        ));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// Adds float vectors (with min/max, which glTF requires for POSITION); returns the
    /// accessor index.
    fn floats<const N: usize>(&mut self, data: &[[f32; N]]) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let view = self.push_view(&bytes);
        let bound = |f: fn(f32, f32) -> f32, start: f32| -> String {
            let values: Vec<String> = (0..N)
                .map(|k| data.iter().fold(start, |acc, v| f(acc, v[k])).to_string())
                .collect();
            values.join(",")
        };
        let ty = ["SCALAR", "VEC2", "VEC3", "VEC4"][N - 1];
        self.accessors.push(format!(
            r#"{{"bufferView":{view},"componentType":5126,"count":{},"type":"{ty}","min":[{}],"max":[{}]}}"#,
            data.len(),
            bound(f32::min, f32::INFINITY),
            bound(f32::max, f32::NEG_INFINITY)
        ));
        self.accessors.len() - 1
    }

    fn indices(&mut self, data: &[u32]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.push_view(&bytes);
        self.accessors.push(format!(
            r#"{{"bufferView":{view},"componentType":5125,"count":{},"type":"SCALAR"}}"#,
            data.len()
        ));
        self.accessors.len() - 1
    }

    /// The glTF JSON; `rest` holds the top-level members "meshes", "nodes", ... (without
    /// the braces), and `buffer_uri` the buffer's URI (`None`: the GLB binary chunk).
    fn json(&self, rest: &str, buffer_uri: Option<&str>) -> String {
        let uri = buffer_uri.map_or(String::new(), |u| format!(r#","uri":"{u}""#));
        format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":{}{uri}}}],"bufferViews":[{}],"accessors":[{}],{rest}}}"#,
            self.bin.len(),
            self.views.join(","),
            self.accessors.join(",")
        )
    }

    /// Writes `name.gltf` and `name.bin` into `dir`; returns the `.gltf` path.
    fn write_gltf(&self, dir: &TempDir, name: &str, rest: &str) -> PathBuf {
        dir.write(&format!("{name}.bin"), &self.bin);
        dir.write(
            &format!("{name}.gltf"),
            self.json(rest, Some(&format!("{name}.bin"))),
        )
    }

    fn glb(&self, rest: &str) -> Vec<u8> {
        let mut json = self.json(rest, None).into_bytes();
        pad_to_4(&mut json, b' ');
        let mut bin = self.bin.clone();
        pad_to_4(&mut bin, 0);
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::new();
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }
}

/// GLB chunks and buffer views start at multiples of 4 bytes.
fn pad_to_4(bytes: &mut Vec<u8>, filler: u8) {
    bytes.resize(bytes.len().next_multiple_of(4), filler);
}

/// One triangle in the z = 0 plane, counter-clockwise seen from +Z.
const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// A model of one indexed triangle, drawn by node 0 with the given node JSON members.
fn triangle_model(node: &str) -> (GltfWriter, String) {
    let mut w = GltfWriter::default();
    let pos = w.floats(&TRIANGLE);
    let idx = w.indices(&[0, 1, 2]);
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{pos}}},"indices":{idx}}}]}}],"nodes":[{{"mesh":0{node}}}],"scenes":[{{"nodes":[0]}}],"scene":0"#
    );
    (w, rest)
}

fn geometric_normal(mesh: &Mesh, triangle: usize) -> Vec3 {
    let p = |k: usize| Vec3::from(mesh.positions[mesh.indices[3 * triangle + k] as usize]);
    (p(1) - p(0)).cross(p(2) - p(0)).normalize()
}

fn assert_mesh_consistent(mesh: &Mesh) {
    assert_eq!(mesh.normals.len(), mesh.positions.len(), "{}", mesh.name);
    assert!(mesh.texcoords.is_empty() || mesh.texcoords.len() == mesh.positions.len());
    assert_eq!(mesh.indices.len() % 3, 0);
    assert!(mesh
        .indices
        .iter()
        .all(|&i| (i as usize) < mesh.positions.len()));
    for n in &mesh.normals {
        assert!(
            (Vec3::from(*n).length() - 1.0).abs() < 1e-4,
            "normal {n:?} not unit"
        );
    }
    assert_eq!(mesh.bounds, Aabb::from_points(&mesh.positions));
}

// ---------------------------------------------------------------------------------------------
// The built-in default scene and the committed model.

#[test]
fn default_scene_has_spot_on_the_ground_and_the_embedded_map() {
    let scene = Scene::default_scene().unwrap();
    assert_eq!(scene.triangle_count(), 5856 + 2);
    assert_eq!(scene.meshes.len(), 2);
    let (spot, ground) = (&scene.meshes[0], &scene.meshes[1]);
    assert!(spot.casts_shadow && !spot.is_ground);
    assert!(ground.is_ground && !ground.casts_shadow);
    assert_mesh_consistent(spot);
    assert_mesh_consistent(ground);
    assert!(spot.bounds.min.y.abs() < 1e-4, "spot rests on y = 0");
    assert_eq!(scene.bounds.min.x, -10.0);
    assert_eq!(
        (scene.file.render.width, scene.file.render.height),
        (256, 256)
    );
    match scene.environment {
        EnvironmentSource::Embedded { name, bytes } => {
            assert_eq!(name, "studio.exr");
            assert_eq!(&bytes[..4], &[0x76, 0x2f, 0x31, 0x01], "OpenEXR magic");
        }
        other => panic!("expected the embedded map, got {other:?}"),
    }
}

/// The band under the horizon the objects see past the ground's edge: `atan(top / gap)`.
#[test]
fn horizon_band_follows_the_objects_and_the_ground() {
    let mut scene = Scene::default_scene().unwrap();
    let objects = scene.object_bounds();
    let reach = objects.min.abs().max(objects.max.abs());
    let gap = 10.0 - reach.x.max(reach.z);
    let expected = (objects.max.y / gap).atan();
    assert!((scene.horizon_band() - expected).abs() < 1e-6);
    assert!(scene.horizon_band() > 0.05 && scene.horizon_band() < 0.2);
    // A ground no larger than the objects' footprint: the whole lower hemisphere.
    scene.file.ground.size = reach.x.min(reach.z);
    assert_eq!(scene.horizon_band(), std::f32::consts::FRAC_PI_2);
    // Objects below the ground, or no ground: no band.
    scene.file.ground.height = objects.max.y + 1.0;
    assert_eq!(scene.horizon_band(), 0.0);
    scene.file.ground.enabled = false;
    assert_eq!(scene.horizon_band(), 0.0);
}

#[test]
fn default_camera_frames_the_whole_model() {
    let scene = Scene::default_scene().unwrap();
    let (w, h) = (scene.file.render.width, scene.file.render.height);
    let (near, far) = scene.depth_range();
    let view_projection = scene.camera.view_projection(w as f32 / h as f32, near, far);
    for corner in scene.object_bounds().corners() {
        let clip = view_projection * corner.extend(1.0);
        let ndc = clip.xyz() / clip.w;
        assert!(
            ndc.x.abs() < 1.0 && ndc.y.abs() < 1.0,
            "corner {corner} outside: {ndc}"
        );
        assert!((0.0..=1.0).contains(&ndc.z));
    }
    // The centre ray hits the model's box.
    let (origin, dir) = scene.camera.pixel_ray(w as f32 / 2.0, h as f32 / 2.0, w, h);
    let b = scene.object_bounds();
    let t0 = (b.min - origin) / dir;
    let t1 = (b.max - origin) / dir;
    assert!(t0.min(t1).max_element() < t0.max(t1).min_element());
}

#[test]
fn default_toml_on_disk_loads_like_the_built_in_scene() {
    let from_disk = Scene::load(&repo_asset("default.toml")).unwrap();
    let built_in = Scene::default_scene().unwrap();
    assert_eq!(from_disk.meshes, built_in.meshes);
    assert_eq!(from_disk.camera, built_in.camera);
}

#[test]
fn spot_glb_loads_in_model_space() {
    let meshes = load_gltf(&repo_asset("spot.glb")).unwrap();
    assert_eq!(meshes.len(), 1);
    let spot = &meshes[0];
    assert_eq!(spot.name, "spot");
    assert_eq!(spot.triangle_count(), 5856);
    assert_mesh_consistent(spot);
    assert!((spot.bounds.size().max_element() - 1.0).abs() < 1e-3);
    assert_eq!(spot.material, Material::default());
}

#[test]
fn shared_models_load_with_their_triangle_counts() {
    let dir = Path::new(MANIFEST_DIR).join("../shared/assets/models");
    if !dir.is_dir() {
        common::missing_input(&format!(
            "{} (test models are not in the repository)",
            dir.display()
        ));
        return;
    }
    for (name, triangles) in [
        ("beast.glb", 64_618),
        ("stanford-bunny.glb", 69_451),
        ("nefertiti.glb", 99_938),
        ("ogre.glb", 124_008),
        ("beast-x16.glb", 1_033_888),
    ] {
        let path = dir.join(name);
        if !path.exists() {
            common::missing_input(&format!("{}", path.display()));
            continue;
        }
        let meshes = load_gltf(&path).unwrap();
        let count: usize = meshes.iter().map(Mesh::triangle_count).sum();
        assert_eq!(count, triangles, "{name}");
        meshes.iter().for_each(assert_mesh_consistent);
    }
}

// ---------------------------------------------------------------------------------------------
// The scene file.

const CONTRACT_EXAMPLE: &str = r#"
[environment]
path = "hdri/studio.exr"
intensity = 1.0          # scale applied to the map
rotation_deg = 0.0       # about +Y

[camera]
position = [0.0, 0.6, 1.6]
target = [0.0, 0.35, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 40.0

[[object]]               # repeatable
path = "models/spot.glb"
translate = [0.0, 0.0, 0.0]
rotate_y_deg = 0.0
scale = 1.0
[object.material]        # optional: overrides every material of this object
base_color = [0.8, 0.8, 0.8]
roughness = 1.0          # glossiness = 1 - roughness
metallic = 0.0           # reflectivity

[ground]                 # an infinite-looking plane at y = height that receives shadows
enabled = true
height = 0.0
size = 20.0              # side of the square in metres, centred under the origin (default 20)
albedo = [0.5, 0.5, 0.5]
shadow_catcher = false   # true: show the environment behind it, darkened by the objects' shadows

[render]                 # defaults for the options above
width = 256
height = 256
lights = 64
method = "median-cut"
ssaa = 1
exposure = 1.0
glow = true
shadows = true
"#;

#[test]
fn contract_example_parses_to_the_defaults() {
    let file = parse(CONTRACT_EXAMPLE).unwrap();
    assert_eq!(file.environment.path, Path::new("hdri/studio.exr"));
    assert_eq!(file.camera, CameraDesc::default());
    assert_eq!(file.ground, GroundDesc::default());
    assert_eq!(file.render, RenderDesc::default());
    assert_eq!(file.objects.len(), 1);
    let mut expected = ObjectDesc::new("models/spot.glb");
    expected.material = Some(MaterialDesc::default());
    assert_eq!(file.objects[0], expected);
    assert_eq!(file.origin, Path::new("test.toml"));
}

#[test]
fn empty_file_takes_every_default() {
    let file = parse("").unwrap();
    let defaults = SceneFile {
        origin: PathBuf::from("test.toml"),
        ..SceneFile::default()
    };
    assert_eq!(file, defaults);
    assert!(file.objects.is_empty());
    assert_eq!(file.environment.path, Path::new("builtin:studio.exr"));
    assert_eq!(file.render.hemisphere, None);
    assert_eq!(file.render.batch, None);
}

#[test]
fn hemisphere_defaults_follow_the_ground() {
    assert_eq!(parse("").unwrap().hemisphere(), "full");
    assert_eq!(parse("[ground]").unwrap().hemisphere(), "upper");
    assert_eq!(
        parse("[ground]\nenabled = false").unwrap().hemisphere(),
        "full"
    );
    let explicit = parse("[render]\nhemisphere = \"full\"").unwrap();
    assert_eq!(explicit.hemisphere(), "full");
}

#[test]
fn optional_render_fields_parse() {
    let file = parse("[render]\nhemisphere = \"full\"\nbatch = 4\nshadow_res = 512").unwrap();
    assert_eq!(file.render.hemisphere.as_deref(), Some("full"));
    assert_eq!(file.render.batch, Some(4));
    assert_eq!(file.render.shadow_res, 512);
}

#[test]
fn unknown_keys_are_errors_that_name_the_key() {
    for (text, key) in [
        ("colour = 1", "colour"),
        ("[camera]\nfov = 40.0", "fov"),
        ("[environment]\nexposure = 2.0", "exposure"),
        ("[[object]]\npath = \"a.glb\"\nrotate = 3.0", "rotate"),
        (
            "[[object]]\npath = \"a.glb\"\n[object.material]\nroughnes = 0.5",
            "roughnes",
        ),
        ("[ground]\ncolor = [1.0, 1.0, 1.0]", "color"),
        ("[render]\nwidht = 100", "widht"),
        ("[lights]\ncount = 4", "lights"),
    ] {
        let error = parse(text).unwrap_err();
        assert!(
            matches!(error, SceneError::Syntax { .. }),
            "{text}: {error}"
        );
        assert_error(error, &["test.toml", key]);
    }
}

#[test]
fn bad_values_name_the_file_and_the_field() {
    for (text, field) in [
        ("[camera]\nfov_y_deg = 0.0", "camera.fov_y_deg"),
        ("[camera]\nfov_y_deg = 180.0", "camera.fov_y_deg"),
        ("[camera]\nfov_y_deg = nan", "camera.fov_y_deg"),
        ("[camera]\nposition = [0.0, 0.35, 0.0]", "camera.target"),
        ("[camera]\nup = [0.0, 0.0, 0.0]", "camera.up"),
        ("[camera]\nposition = [0.0, 5.0, 0.0]\ntarget = [0.0, 0.0, 0.0]", "camera.up"),
        ("[camera]\nposition = [inf, 0.0, 0.0]", "camera.position"),
        ("[environment]\nintensity = -1.0", "environment.intensity"),
        ("[[object]]\npath = \"a.glb\"\nscale = 0.0", "object[0].scale"),
        ("[[object]]\npath = \"\"", "object[0].path"),
        ("[[object]]\npath = \"a.glb\"\n[[object]]\npath = \"b.glb\"\ntranslate = [nan, 0.0, 0.0]", "object[1].translate"),
        ("[[object]]\npath = \"a.glb\"\n[object.material]\nroughness = 1.5", "object[0].material.roughness"),
        ("[[object]]\npath = \"a.glb\"\n[object.material]\nmetallic = -0.1", "object[0].material.metallic"),
        ("[[object]]\npath = \"a.glb\"\n[object.material]\nbase_color = [2.0, 0.0, 0.0]", "object[0].material.base_color"),
        ("[ground]\nsize = -3.0", "ground.size"),
        ("[ground]\nalbedo = [0.5, 0.5, 1.5]", "ground.albedo"),
        ("[render]\nwidth = 0", "render.width"),
        ("[render]\nheight = 100000", "render.height"),
        ("[render]\nlights = 0", "render.lights"),
        ("[render]\nlights = 8\nbatch = 9", "render.batch"),
        ("[render]\nssaa = 0", "render.ssaa"),
        ("[render]\nwidth = 8192\nssaa = 4", "render.ssaa"),
        ("[render]\nshadow_res = 1", "render.shadow_res"),
        ("[render]\nexposure = 0.0", "render.exposure"),
        ("[render]\nmethod = \"\"", "render.method"),
    ] {
        let error = parse(text).unwrap_err();
        assert!(matches!(error, SceneError::InvalidValue { .. }), "{text}: {error}");
        assert_error(error, &["test.toml", field]);
    }
}

#[test]
fn wrong_types_and_syntax_errors_give_the_line() {
    for (text, line) in [
        ("[camera]\nfov_y_deg = \"wide\"", "line 2"),
        ("[render]\n\nwidth = -5", "line 3"),
        ("[camera\nfov_y_deg = 40.0", "line 1"),
        ("[camera]\nposition = [0.0, 1.0]", "line 2"),
        ("[[object]]\nscale = 2.0", "path"),
    ] {
        let error = parse(text).unwrap_err();
        assert!(
            matches!(error, SceneError::Syntax { .. }),
            "{text}: {error}"
        );
        assert_error(error, &["test.toml", line]);
    }
}

#[test]
fn missing_scene_file_is_an_io_error_naming_it() {
    let error = Scene::load(Path::new("/nonexistent/scene.toml")).unwrap_err();
    assert!(matches!(error, SceneError::Io { .. }));
    assert_error(error, &["/nonexistent/scene.toml"]);
}

#[test]
fn validate_catches_command_line_edits() {
    let mut file = SceneFile::built_in().unwrap();
    file.render.ssaa = 0;
    assert_error(
        Scene::from_file_desc(file, Path::new(".")).unwrap_err(),
        &["render.ssaa"],
    );
}

#[test]
fn unknown_builtin_asset_is_an_error() {
    let file = parse("[environment]\npath = \"builtin:nope.exr\"").unwrap();
    let error = Scene::from_file_desc(file, Path::new(".")).unwrap_err();
    assert_error(
        error,
        &["test.toml", "environment.path", "nope.exr", "studio.exr"],
    );
}

// ---------------------------------------------------------------------------------------------
// Scenes from files: relative paths, object transforms, material overrides.

#[test]
fn scene_paths_are_relative_to_the_scene_file() {
    let dir = TempDir::new("relative");
    std::fs::create_dir_all(dir.0.join("models")).unwrap();
    std::fs::copy(repo_asset("spot.glb"), dir.0.join("models/cow.glb")).unwrap();
    let scene_path = dir.write(
        "scene.toml",
        "[environment]\npath = \"maps/sky.hdr\"\n[[object]]\npath = \"models/cow.glb\"\n[ground]\nenabled = false",
    );
    let scene = Scene::load(&scene_path).unwrap();
    assert_eq!(
        scene.environment,
        EnvironmentSource::File(dir.0.join("maps/sky.hdr"))
    );
    assert_eq!(scene.meshes.len(), 1);
    assert_eq!(scene.triangle_count(), 5856);
}

#[test]
fn object_transform_and_material_override_apply() {
    let scene_text = r#"
        [[object]]
        path = "builtin:spot.glb"
        translate = [2.0, 0.5, 0.0]
        rotate_y_deg = 90.0
        scale = 2.0
        casts_shadow = false
        [object.material]
        base_color = [0.9, 0.1, 0.1]
        roughness = 0.3
        metallic = 1.0
        [ground]
        enabled = false
    "#;
    let model = load_gltf(&repo_asset("spot.glb")).unwrap().remove(0);
    let scene = Scene::from_file_desc(parse(scene_text).unwrap(), Path::new(".")).unwrap();
    assert_eq!(scene.meshes.len(), 1);
    let mesh = &scene.meshes[0];
    assert!(!mesh.casts_shadow);
    assert_eq!(mesh.material.base_color, [0.9, 0.1, 0.1, 1.0]);
    assert_eq!(
        (mesh.material.roughness, mesh.material.metallic),
        (0.3, 1.0)
    );
    // Rotating 90 degrees about +Y maps model z to world x: the extents swap, then scale.
    let (before, after) = (model.bounds.size(), mesh.bounds.size());
    assert!((after.x - 2.0 * before.z).abs() < 1e-4 && (after.z - 2.0 * before.x).abs() < 1e-4);
    assert!((mesh.bounds.min.y - 0.5).abs() < 1e-4);
    assert!((mesh.bounds.center().x - 2.0).abs() < 0.05);
    assert_mesh_consistent(mesh);
    assert_eq!(scene.bounds, mesh.bounds);
}

#[test]
fn ground_is_a_square_facing_up() {
    let ground = ground_mesh(&GroundDesc {
        height: -0.25,
        size: 4.0,
        albedo: [0.2, 0.3, 0.4],
        ..GroundDesc::default()
    });
    assert_eq!(ground.triangle_count(), 2);
    assert_eq!(ground.bounds.min, Vec3::new(-2.0, -0.25, -2.0));
    assert_eq!(ground.bounds.max, Vec3::new(2.0, -0.25, 2.0));
    assert_eq!(ground.material.base_color, [0.2, 0.3, 0.4, 1.0]);
    for t in 0..2 {
        assert!(geometric_normal(&ground, t).abs_diff_eq(Vec3::Y, 1e-6));
    }
    assert_mesh_consistent(&ground);
}

// ---------------------------------------------------------------------------------------------
// glTF features.

#[test]
fn non_indexed_triangles_get_indices_and_area_weighted_normals() {
    let dir = TempDir::new("nonindexed");
    let mut w = GltfWriter::default();
    // Two triangles sharing no vertices; the second one is tilted.
    let pos = w.floats(&[
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, -1.0],
        [0.0, 1.0, 0.0],
    ]);
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{pos}}}}}]}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#
    );
    let meshes = load_gltf(&w.write_gltf(&dir, "tri", &rest)).unwrap();
    let mesh = &meshes[0];
    assert_eq!(mesh.indices, vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(mesh.normals[0], [0.0, 0.0, 1.0]);
    assert_eq!(mesh.normals[3], [1.0, 0.0, 0.0]);
    assert!(mesh.texcoords.is_empty());
}

#[test]
fn shared_vertex_normals_are_area_weighted() {
    // Vertex 0 is shared by a big triangle facing +Z and a small one facing +X.
    let positions = [
        [0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.0, 2.0, 0.0],
        [0.0, 0.0, -1.0],
        [0.0, 1.0, 0.0],
    ];
    let normals = area_weighted_normals(&positions, &[0, 1, 2, 0, 3, 4]);
    // Cross products have lengths 4 (+Z) and 1 (+X) here.
    let expected = Vec3::new(1.0, 0.0, 4.0).normalize();
    assert!(Vec3::from(normals[0]).abs_diff_eq(expected, 1e-6));
}

#[test]
fn node_transforms_move_positions_and_normals() {
    let dir = TempDir::new("nodes");
    // Non-uniform scale then a rotation of 90 degrees about +X, then a translation, as a
    // child of a node that translates again.
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let (mut w, _) = triangle_model("");
    let n = w.floats(&[[0.0, 0.0, 1.0]; 3]);
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":{n}}},"indices":1}}]}}],"nodes":[{{"children":[1],"translation":[0,0,5]}},{{"mesh":0,"translation":[1,2,3],"rotation":[{s},0,0,{s}],"scale":[2,3,1]}}],"scenes":[{{"nodes":[0]}}]"#
    );
    let mesh = load_gltf(&w.write_gltf(&dir, "tri", &rest))
        .unwrap()
        .remove(0);
    // (1,0,0) -> scale (2,0,0) -> rotate (2,0,0) -> + (1,2,8)
    assert!(Vec3::from(mesh.positions[1]).abs_diff_eq(Vec3::new(3.0, 2.0, 8.0), 1e-5));
    // (0,1,0) -> (0,3,0) -> rotate about X by 90: (0,0,3) -> (1,2,11)
    assert!(Vec3::from(mesh.positions[2]).abs_diff_eq(Vec3::new(1.0, 2.0, 11.0), 1e-5));
    // The normal follows the surface: +Z rotates to -Y.
    for t in 0..1 {
        let normal = Vec3::from(mesh.normals[mesh.indices[t] as usize]);
        assert!(normal.abs_diff_eq(Vec3::NEG_Y, 1e-5), "{normal}");
        assert!(geometric_normal(&mesh, t).abs_diff_eq(normal, 1e-5));
    }
}

#[test]
fn mirroring_node_keeps_front_faces_counter_clockwise() {
    let dir = TempDir::new("mirror");
    let (w, rest) = triangle_model(r#","scale":[-1,1,1]"#);
    let mesh = load_gltf(&w.write_gltf(&dir, "tri", &rest))
        .unwrap()
        .remove(0);
    // Computed normals before the transform face +Z; mirroring x keeps them +Z, and the
    // reversed winding keeps the geometric normal agreeing with them.
    assert!(Vec3::from(mesh.normals[0]).abs_diff_eq(Vec3::Z, 1e-6));
    assert!(geometric_normal(&mesh, 0).abs_diff_eq(Vec3::Z, 1e-6));
}

#[test]
fn materials_group_primitives_and_read_factors() {
    let dir = TempDir::new("materials");
    let (mut w, _) = triangle_model("");
    let uv = w.floats(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
    let prim = |m: usize| {
        format!(r#"{{"attributes":{{"POSITION":0,"TEXCOORD_0":{uv}}},"indices":1,"material":{m}}}"#)
    };
    let rest = format!(
        r#""meshes":[{{"primitives":[{},{},{}]}}],"materials":[{{"name":"red","pbrMetallicRoughness":{{"baseColorFactor":[1,0,0,1],"metallicFactor":0.25,"roughnessFactor":0.5}}}},{{"name":"plain"}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#,
        prim(0),
        prim(1),
        prim(0)
    );
    let meshes = load_gltf(&w.write_gltf(&dir, "tri", &rest)).unwrap();
    assert_eq!(meshes.len(), 2);
    let (red, plain) = (&meshes[0], &meshes[1]);
    assert_eq!(red.name, "tri/red");
    assert_eq!(red.triangle_count(), 2);
    assert_eq!(red.indices, vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(red.texcoords.len(), 6);
    assert_eq!(red.material.base_color, [1.0, 0.0, 0.0, 1.0]);
    assert_eq!((red.material.roughness, red.material.metallic), (0.5, 0.25));
    // A glTF material without factors takes glTF's defaults (metallic 1).
    assert_eq!(
        (plain.material.roughness, plain.material.metallic),
        (1.0, 1.0)
    );
    meshes.iter().for_each(assert_mesh_consistent);
}

#[test]
fn glb_with_binary_chunk_loads_from_bytes() {
    let (w, rest) = triangle_model("");
    let meshes = load_gltf_bytes(&w.glb(&rest), Path::new("tri.glb"), None).unwrap();
    assert_eq!(meshes[0].triangle_count(), 1);
    assert_eq!(meshes[0].name, "tri");
}

#[test]
fn sparse_accessor_substitutes_values() {
    let dir = TempDir::new("sparse");
    let (mut w, _) = triangle_model("");
    let targets = w.push_view(&[2u8, 0, 0, 0]);
    let moved: Vec<u8> = [0.0f32, 5.0, 0.0]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let values = w.push_view(&moved);
    // A copy of the triangle's positions (view 0) whose vertex 2 moves to (0, 5, 0).
    w.accessors.push(format!(
        r#"{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,5,0],"sparse":{{"count":1,"indices":{{"bufferView":{targets},"componentType":5121}},"values":{{"bufferView":{values}}}}}}}"#
    ));
    let pos = w.accessors.len() - 1;
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{pos}}},"indices":1}}]}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#
    );
    let mesh = load_gltf(&w.write_gltf(&dir, "tri", &rest))
        .unwrap()
        .remove(0);
    assert_eq!(
        mesh.positions,
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 5.0, 0.0]]
    );
}

// ---------------------------------------------------------------------------------------------
// Broken models: each is a one-line error naming the file, never a panic.

fn load_error(path: &Path) -> SceneError {
    load_gltf(path).expect_err("broken model must not load")
}

#[test]
fn missing_model_file() {
    assert_error(
        load_error(Path::new("/nonexistent/model.glb")),
        &["/nonexistent/model.glb"],
    );
    let dir = TempDir::new("missing-model");
    let scene = dir.write("s.toml", "[[object]]\npath = \"gone.glb\"");
    assert_error(Scene::load(&scene).unwrap_err(), &["gone.glb"]);
}

#[test]
fn truncated_glb_files() {
    let dir = TempDir::new("truncated");
    let spot = std::fs::read(repo_asset("spot.glb")).unwrap();
    for cut in [0, 3, 11, 12, 20, 100, spot.len() / 2, spot.len() - 1] {
        let path = dir.write("cut.glb", &spot[..cut]);
        assert_error(load_error(&path), &["cut.glb"]);
    }
    // A header whose length field is smaller than the header itself.
    let mut header = b"glTF".to_vec();
    header.extend_from_slice(&2u32.to_le_bytes());
    header.extend_from_slice(&4u32.to_le_bytes());
    assert_error(load_error(&dir.write("short.glb", &header)), &["short.glb"]);
}

#[test]
fn garbage_files() {
    let dir = TempDir::new("garbage");
    let noise: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    assert_error(load_error(&dir.write("noise.glb", &noise)), &["noise.glb"]);
    assert_error(load_error(&dir.write("text.gltf", "hello")), &["text.gltf"]);
    assert_error(load_error(&dir.write("empty.gltf", "")), &["empty.gltf"]);
    assert_error(
        load_error(&dir.write("v1.gltf", r#"{"asset":{"version":"1.0"}}"#)),
        &["v1.gltf", "version 1.0"],
    );
}

#[test]
fn gltf_whose_buffer_file_is_missing() {
    let dir = TempDir::new("nobuffer");
    let (w, rest) = triangle_model("");
    let path = dir.write("tri.gltf", w.json(&rest, Some("tri.bin")));
    assert_error(load_error(&path), &["tri.gltf", "tri.bin"]);
    // A buffer file shorter than declared.
    dir.write("tri.bin", &w.bin[..8]);
    assert_error(load_error(&path), &["tri.gltf", "buffer 0"]);
}

#[test]
fn mesh_without_triangles() {
    let dir = TempDir::new("points");
    let mut w = GltfWriter::default();
    let pos = w.floats(&TRIANGLE);
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{pos}}},"mode":0}}]}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#
    );
    assert_error(
        load_error(&w.write_gltf(&dir, "pts", &rest)),
        &["pts.gltf", "no triangles"],
    );
    // No meshes at all.
    let empty = dir.write("empty.gltf", r#"{"asset":{"version":"2.0"}}"#);
    assert_error(load_error(&empty), &["empty.gltf", "no triangles"]);
}

#[test]
fn nan_positions() {
    let dir = TempDir::new("nan");
    let mut w = GltfWriter::default();
    let pos = w.floats(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{pos}}}}}]}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#
    );
    assert_error(
        load_error(&w.write_gltf(&dir, "nan", &rest)),
        &["nan.gltf", "POSITION 1"],
    );
}

#[test]
fn bad_indices_and_accessors() {
    let dir = TempDir::new("accessors");
    let mut w = GltfWriter::default();
    let pos = w.floats(&TRIANGLE);
    let out_of_range = w.indices(&[0, 1, 7]);
    let two = w.indices(&[0, 1]);
    let uv = w.floats(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
    for (name, primitive, needle) in [
        (
            "range",
            format!(r#""POSITION":{pos}}},"indices":{out_of_range}"#),
            "index 7",
        ),
        (
            "partial",
            format!(r#""POSITION":{pos}}},"indices":{two}"#),
            "whole number",
        ),
        ("vec2", format!(r#""POSITION":{uv}}}"#), "POSITION"),
        (
            "normals",
            format!(r#""POSITION":{pos},"NORMAL":{uv}}}"#),
            "NORMAL",
        ),
        (
            "float-indices",
            format!(r#""POSITION":{pos}}},"indices":{pos}"#),
            "indices",
        ),
    ] {
        let rest = format!(
            r#""meshes":[{{"primitives":[{{"attributes":{{{primitive}}}]}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#
        );
        let error = load_error(&w.write_gltf(&dir, name, &rest));
        assert_error(error, &[&format!("{name}.gltf"), needle]);
    }
}

#[test]
fn views_outside_their_buffer() {
    let dir = TempDir::new("views");
    let (w, rest) = triangle_model("");
    let json = w
        .json(&rest, Some("tri.bin"))
        .replace(r#""byteLength":36}"#, r#""byteLength":360}"#);
    dir.write("tri.bin", &w.bin);
    assert_error(load_error(&dir.write("tri.gltf", json)), &["tri.gltf"]);
}

#[test]
fn node_cycle_is_an_error_not_a_hang() {
    let dir = TempDir::new("cycle");
    let (w, _) = triangle_model("");
    let rest = r#""meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],"nodes":[{"children":[1]},{"mesh":0,"children":[0]}],"scenes":[{"nodes":[0]}]"#;
    assert_error(
        load_error(&w.write_gltf(&dir, "cycle", rest)),
        &["cycle.gltf"],
    );
}

#[test]
fn bad_uris() {
    let dir = TempDir::new("uris");
    let (w, rest) = triangle_model("");
    for (name, uri) in [
        ("http", "http://example.com/x.bin"),
        ("utf8", "%FF%FE.bin"),
        ("data", "data:application/octet-stream;base64,@@@"),
    ] {
        let path = dir.write(&format!("{name}.gltf"), w.json(&rest, Some(uri)));
        assert_error(load_error(&path), &[&format!("{name}.gltf")]);
    }
    // An external buffer with no directory to look in.
    let json = w.json(&rest, Some("tri.bin"));
    let error = load_gltf_bytes(json.as_bytes(), Path::new("mem.gltf"), None).unwrap_err();
    assert_error(error, &["mem.gltf", "tri.bin"]);
}

// ---------------------------------------------------------------------------------------------
// Textures.

/// A minimal PNG encoder (stored, uncompressed deflate) for RGB8 test images.
fn png_rgb8(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 == 1 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }
    fn chunk(out: &mut Vec<u8>, kind: &[u8], data: &[u8]) {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let start = out.len();
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        let crc = crc32(&out[start..]);
        out.extend_from_slice(&crc.to_be_bytes());
    }
    let mut raw = Vec::new();
    for row in rgb.chunks(3 * width as usize) {
        raw.push(0); // filter: none
        raw.extend_from_slice(row);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for &byte in &raw {
        a = (a + u32::from(byte)) % 65521;
        b = (b + a) % 65521;
    }
    let mut zlib = vec![0x78, 0x01, 1];
    zlib.extend_from_slice(&(raw.len() as u16).to_le_bytes());
    zlib.extend_from_slice(&(!(raw.len() as u16)).to_le_bytes());
    zlib.extend_from_slice(&raw);
    zlib.extend_from_slice(&((b << 16) | a).to_be_bytes());

    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    chunk(&mut png, b"IHDR", &ihdr);
    chunk(&mut png, b"IDAT", &zlib);
    chunk(&mut png, b"IEND", &[]);
    png
}

#[test]
fn base_color_texture_is_decoded_with_its_wrap_modes() {
    let dir = TempDir::new("texture");
    let (mut w, _) = triangle_model("");
    let uv = w.floats(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
    let png = png_rgb8(2, 1, &[255, 0, 0, 0, 0, 255]);
    let image_view = w.push_view(&png);
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":{uv}}},"indices":1,"material":0}}]}}],"materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],"textures":[{{"source":0,"sampler":0}}],"samplers":[{{"wrapS":33071,"wrapT":33648}}],"images":[{{"bufferView":{image_view},"mimeType":"image/png"}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#
    );
    let path = w.write_gltf(&dir, "tex", &rest);
    let mesh = load_gltf(&path).unwrap().remove(0);
    let texture = mesh.material.base_color_texture.expect("texture");
    assert_eq!((texture.width, texture.height), (2, 1));
    assert_eq!(texture.rgba8, vec![255, 0, 0, 255, 0, 0, 255, 255]);
    assert_eq!(
        (texture.wrap_u, texture.wrap_v),
        (WrapMode::ClampToEdge, WrapMode::MirroredRepeat)
    );
    assert_eq!(mesh.texcoords.len(), 3);

    // The same image as a file next to the model, and then as a broken file.
    dir.write("tex.png", &png);
    let external = w.json(&rest, Some("tex.bin")).replace(
        &format!(r#"{{"bufferView":{image_view},"mimeType":"image/png"}}"#),
        r#"{"uri":"tex.png"}"#,
    );
    let path = dir.write("ext.gltf", &external);
    assert!(load_gltf(&path).unwrap()[0]
        .material
        .base_color_texture
        .is_some());
    dir.write("tex.png", &png[..png.len() / 2]);
    assert_error(load_error(&path), &["ext.gltf", "image 0"]);
}

// ---------------------------------------------------------------------------------------------
// The camera.

fn test_camera() -> Camera {
    Camera {
        position: Vec3::new(1.0, 2.0, 3.0),
        target: Vec3::new(0.0, 0.5, 0.0),
        up: Vec3::Y,
        fov_y_deg: 50.0,
    }
}

#[test]
fn view_puts_the_target_on_the_negative_z_axis() {
    let camera = test_camera();
    let target = camera.view().transform_point3(camera.target);
    let distance = (camera.target - camera.position).length();
    assert!(
        target.abs_diff_eq(Vec3::new(0.0, 0.0, -distance), 1e-5),
        "{target}"
    );
    assert!(camera
        .view()
        .transform_point3(camera.position)
        .abs_diff_eq(Vec3::ZERO, 1e-5));
}

#[test]
fn projection_is_vulkan_depth_zero_to_one_with_y_down() {
    let camera = test_camera();
    let (near, far) = (0.5, 20.0);
    let projection = camera.projection(1.5, near, far);
    let ndc = |p: Vec3| {
        let clip = projection * p.extend(1.0);
        clip.xyz() / clip.w
    };
    assert!((ndc(Vec3::new(0.0, 0.0, -near)).z).abs() < 1e-6);
    assert!((ndc(Vec3::new(0.0, 0.0, -far)).z - 1.0).abs() < 1e-6);
    // Up in camera space is up on the screen: negative y in Vulkan's clip space.
    assert!(ndc(Vec3::new(0.0, 1.0, -5.0)).y < 0.0);
    assert!(ndc(Vec3::new(1.0, 0.0, -5.0)).x > 0.0);
    // The top of the vertical field of view lands on y = -1.
    let top = Vec3::new(0.0, (25.0f32).to_radians().tan() * 5.0, -5.0);
    assert!((ndc(top).y + 1.0).abs() < 1e-5);
}

#[test]
fn counter_clockwise_faces_keep_a_positive_vulkan_area() {
    // Vulkan's polygon area in framebuffer coordinates (y down), whose sign picks the
    // facing: positive is counter-clockwise (VkFrontFace COUNTER_CLOCKWISE).
    let camera = Camera {
        position: Vec3::new(0.2, 0.3, 4.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y_deg: 40.0,
    };
    let (w, h) = (640.0, 480.0);
    let view_projection = camera.view_projection(w / h, 0.1, 10.0);
    let framebuffer: Vec<(f32, f32)> = TRIANGLE
        .iter()
        .map(|&p| {
            let clip = view_projection * Vec3::from(p).extend(1.0);
            let ndc = clip.xyz() / clip.w;
            ((ndc.x + 1.0) * 0.5 * w, (ndc.y + 1.0) * 0.5 * h)
        })
        .collect();
    let area: f32 = -0.5
        * (0..3)
            .map(|i| {
                let (a, b) = (framebuffer[i], framebuffer[(i + 1) % 3]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum::<f32>();
    assert!(area > 0.0, "area {area}");
}

#[test]
fn pixel_rays_go_through_their_pixels() {
    let camera = test_camera();
    let (w, h) = (320, 200);
    let view_projection = camera.view_projection(w as f32 / h as f32, 0.1, 100.0);
    for (x, y) in [(0.5, 0.5), (160.0, 100.0), (319.5, 10.25), (33.0, 199.5)] {
        let (origin, dir) = camera.pixel_ray(x, y, w, h);
        assert_eq!(origin, camera.position);
        assert!((dir.length() - 1.0).abs() < 1e-5);
        let clip = view_projection * (origin + 7.0 * dir).extend(1.0);
        let ndc = clip.xyz() / clip.w;
        let pixel = (
            (ndc.x + 1.0) * 0.5 * w as f32,
            (ndc.y + 1.0) * 0.5 * h as f32,
        );
        assert!(
            (pixel.0 - x).abs() < 1e-3 && (pixel.1 - y).abs() < 1e-3,
            "{pixel:?} vs {x},{y}"
        );
    }
    let (_, centre) = camera.pixel_ray(160.0, 100.0, w, h);
    assert!(centre.abs_diff_eq(camera.forward(), 1e-5));
}

#[test]
fn fitted_depth_range_encloses_the_bounds() {
    let camera = test_camera();
    let bounds = Aabb {
        min: Vec3::new(-1.0, 0.0, -1.0),
        max: Vec3::new(1.0, 1.0, 1.0),
    };
    let (near, far) = camera.fit_depth_range(&bounds);
    assert!(0.0 < near && near < far);
    for corner in bounds.corners() {
        let depth = (corner - camera.position).dot(camera.forward());
        assert!(near < depth && depth < far, "{near} < {depth} < {far}");
    }
    // Camera inside the box: near stays positive.
    let (near, far) = Camera {
        position: Vec3::new(0.0, 0.5, 0.0),
        target: Vec3::X,
        ..camera
    }
    .fit_depth_range(&bounds);
    assert!(near > 0.0 && far > 1.0);
}

// ---------------------------------------------------------------------------------------------
// Robustness: mutated files load or fail, but never panic.

#[test]
fn mutated_models_never_panic() {
    let (mut w, _) = triangle_model("");
    let n = w.floats(&[[0.0, 0.0, 1.0]; 3]);
    let uv = w.floats(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
    let image = w.push_view(&png_rgb8(2, 2, &[7; 12]));
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":{n},"TEXCOORD_0":{uv}}},"indices":1,"material":0}}]}}],"materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],"textures":[{{"source":0}}],"images":[{{"bufferView":{image},"mimeType":"image/png"}}],"nodes":[{{"mesh":0,"children":[1]}},{{"mesh":0,"scale":[1,2,3]}}],"scenes":[{{"nodes":[0]}}],"scene":0"#
    );
    let glb = w.glb(&rest);
    // A small deterministic generator (xorshift) picks positions and replacement bytes.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let (mut loaded, mut failed) = (0, 0);
    for _ in 0..3000 {
        let mut bytes = glb.clone();
        for _ in 0..1 + next() % 3 {
            let at = (next() % bytes.len() as u64) as usize;
            // Digits in the JSON mostly stay digits, so indices and counts change but parse.
            bytes[at] = if bytes[at].is_ascii_digit() {
                b'0' + (next() % 10) as u8
            } else {
                next() as u8
            };
        }
        match load_gltf_bytes(&bytes, Path::new("mutant.glb"), None) {
            Ok(meshes) => {
                loaded += 1;
                meshes.iter().for_each(|m| {
                    assert_eq!(m.normals.len(), m.positions.len());
                    assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()));
                });
            }
            Err(error) => {
                failed += 1;
                assert!(!error.to_string().contains('\n'));
            }
        }
    }
    eprintln!("mutated models: {loaded} loaded, {failed} rejected");
    assert!(loaded > 0 && failed > 0);
}

#[test]
fn mutated_scene_files_never_panic() {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let original = CONTRACT_EXAMPLE.as_bytes();
    for _ in 0..2000 {
        let mut bytes = original.to_vec();
        for _ in 0..1 + next() % 3 {
            let at = (next() % bytes.len() as u64) as usize;
            let chars = b" \n[]=.,\"0123456789-+eainfxyz_";
            bytes[at] = chars[(next() % chars.len() as u64) as usize];
        }
        let text = String::from_utf8(bytes).unwrap();
        if let Err(error) = parse(&text) {
            assert!(!error.to_string().contains('\n'), "{error}");
        }
    }
}
