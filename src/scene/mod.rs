//! Scenes: the TOML scene file, glTF models turned into world-space meshes, the ground plane
//! and the camera. Plain Rust, no Vulkan: the frame uploads what [`Scene`] holds.
//!
//! ```no_run
//! use probelight::scene::Scene;
//! let scene = Scene::load(std::path::Path::new("scenes/spot.toml"))?;
//! println!("{} triangles", scene.triangle_count());
//! # Ok::<(), probelight::scene::SceneError>(())
//! ```
//!
//! Paths in a scene file are relative to the file; a path `builtin:NAME` names an asset
//! embedded in the binary (see [`embedded_asset`]), which is how the built-in default scene
//! (`assets/default.toml`) refers to its model and map.

mod accessor;
mod camera;
mod error;
mod file;
mod gltf_json;
pub mod lod;
mod mesh;
mod model;
pub mod solid;
mod topology;
mod validate;

use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec3};

pub use camera::Camera;
pub use error::SceneError;
pub use file::{
    CameraDesc, EnvironmentDesc, GroundDesc, MaterialDesc, ObjectDesc, RenderDesc, SceneFile,
    BUILTIN_PREFIX, MAX_IMAGE_SIDE, MAX_LIGHTS, MAX_SHADOW_BIAS, MAX_SSAA,
};
pub use mesh::{area_weighted_normals, ground_mesh, Aabb, Material, Mesh, Texture, WrapMode};
pub use model::{load_gltf, load_gltf_bytes};

/// The built-in default scene's description; its `builtin:` paths name [`EMBEDDED_ASSETS`].
const DEFAULT_SCENE_TOML: &str = include_str!("../../assets/default.toml");

/// Assets compiled into the binary, by the name a `builtin:` path uses.
const EMBEDDED_ASSETS: [(&str, &[u8]); 2] = [
    ("spot.glb", include_bytes!("../../assets/spot.glb")),
    ("studio.exr", include_bytes!("../../assets/studio.exr")),
];

/// The bytes of the embedded asset `name` (e.g. `"spot.glb"`, `"studio.exr"`).
pub fn embedded_asset(name: &str) -> Option<(&'static str, &'static [u8])> {
    EMBEDDED_ASSETS.iter().copied().find(|(n, _)| *n == name)
}

/// Where the environment map comes from; the env module reads either.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EnvironmentSource {
    File(PathBuf),
    /// A map compiled into the binary; `name` carries the extension that tells the format.
    Embedded {
        name: &'static str,
        bytes: &'static [u8],
    },
}

/// A loaded scene: the description it came from and everything in it in world space.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The (validated) description; its `render`, `environment` and `ground` settings are read
    /// from here.
    pub file: SceneFile,
    pub environment: EnvironmentSource,
    /// Object meshes (one per object and material), then the ground, when enabled.
    pub meshes: Vec<Mesh>,
    pub camera: Camera,
    /// Bounds of all meshes, the ground included.
    pub bounds: Aabb,
}

/// The ground: a square of side `2 * half_size` at `y = height`, centred under the origin.
/// Light from below the horizon reaches an object only past its edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundPlane {
    pub height: f32,
    pub half_size: f32,
}

impl Scene {
    /// Loads a scene file and everything it refers to.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let file = SceneFile::load(path)?;
        Scene::from_file_desc(file, path.parent().unwrap_or(Path::new(".")))
    }

    /// The built-in default scene: the studio map, spot on the ground, 256 x 256.
    pub fn default_scene() -> Result<Scene, SceneError> {
        Scene::from_file_desc(SceneFile::built_in()?, Path::new("."))
    }

    /// Builds a scene from a description, e.g. one that command-line overrides have edited.
    /// Validates it first; relative paths are taken from `base_dir`.
    pub fn from_file_desc(file: SceneFile, base_dir: &Path) -> Result<Scene, SceneError> {
        file.validate()?;
        let environment =
            match resolve(&file, "environment.path", &file.environment.path, base_dir)? {
                Asset::File(path) => EnvironmentSource::File(path),
                Asset::Embedded(name, bytes) => EnvironmentSource::Embedded { name, bytes },
            };

        let mut meshes = Vec::new();
        for (i, object) in file.objects.iter().enumerate() {
            let model = match resolve(&file, &format!("object[{i}].path"), &object.path, base_dir)?
            {
                Asset::File(path) => load_gltf(&path)?,
                Asset::Embedded(name, bytes) => load_gltf_bytes(bytes, Path::new(name), None)?,
            };
            meshes.extend(place_object(model, object));
        }
        if file.ground.enabled {
            meshes.push(ground_mesh(&file.ground));
        }

        let bounds = meshes.iter().fold(Aabb::EMPTY, |b, m| b.union(&m.bounds));
        Ok(Scene {
            camera: Camera::from(&file.camera),
            environment,
            meshes,
            bounds,
            file,
        })
    }

    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(Mesh::triangle_count).sum()
    }

    /// Bounds of the objects alone, without the ground ([`Aabb::EMPTY`] when there are none):
    /// what shadow maps must cover.
    pub fn object_bounds(&self) -> Aabb {
        self.meshes
            .iter()
            .filter(|m| !m.is_ground)
            .fold(Aabb::EMPTY, |b, m| b.union(&m.bounds))
    }

    /// The ground the light batch tests lights under the horizon against, if enabled.
    pub fn ground_plane(&self) -> Option<GroundPlane> {
        let ground = &self.file.ground;
        ground.enabled.then_some(GroundPlane {
            height: ground.height,
            half_size: 0.5 * ground.size,
        })
    }

    /// How far under the horizon (radians) the objects can see the environment past the
    /// ground's edge: `atan(top / gap)`, with `top` the objects' highest point above the ground
    /// and `gap` the least distance from their footprint to the ground's edge, so every
    /// direction some object point sees is inside. 0 without a ground or objects; the whole
    /// lower hemisphere (`pi / 2`) when the objects reach past the edge. Which points see each
    /// of these directions is the light batch's exact test against the ground's square.
    pub fn horizon_band(&self) -> f32 {
        let ground = &self.file.ground;
        let objects = self.object_bounds();
        if !ground.enabled || objects.is_empty() {
            return 0.0;
        }
        let top = objects.max.y - ground.height;
        if top <= 0.0 {
            return 0.0;
        }
        let reach = objects.min.abs().max(objects.max.abs());
        let gap = 0.5 * ground.size - reach.x.max(reach.z);
        if gap <= 0.0 {
            std::f32::consts::FRAC_PI_2
        } else {
            (top / gap).atan()
        }
    }

    /// Frames the objects: the camera keeps its direction and field of view but looks at the
    /// objects' centre from where their bounding sphere fills the view, and the ground (if
    /// any) moves under them and grows to many times their size. For `--model` without a scene
    /// file: the built-in camera suits only the built-in spot, and real models come in any scale
    /// (the Khronos Duck is ~100 units tall).
    pub fn frame_objects(&mut self) {
        let objects = self.object_bounds();
        if objects.is_empty() {
            return;
        }
        let center = objects.center();
        let radius = (0.5 * (objects.max - objects.min).length()).max(1e-6);
        let r = &self.file.render;
        let aspect = r.width as f32 / r.height.max(1) as f32;
        let half_y = 0.5 * self.camera.fov_y_deg.to_radians();
        let half = half_y.min((half_y.tan() * aspect).atan());
        let direction = (self.camera.position - self.camera.target)
            .try_normalize()
            .unwrap_or(Vec3::Z);
        self.camera.target = center;
        self.camera.position = center + direction * (1.05 * radius / half.sin());
        self.file.camera.target = self.camera.target;
        self.file.camera.position = self.camera.position;
        if let Some(ground) = self.meshes.iter_mut().find(|m| m.is_ground) {
            self.file.ground.height = objects.min.y;
            self.file.ground.size = self.file.ground.size.max(20.0 * radius);
            *ground = ground_mesh(&self.file.ground);
        }
        self.bounds = self
            .meshes
            .iter()
            .fold(Aabb::EMPTY, |b, m| b.union(&m.bounds));
    }

    /// Near and far planes for the camera that enclose the whole scene.
    pub fn depth_range(&self) -> (f32, f32) {
        self.camera.fit_depth_range(&self.bounds)
    }
}

impl SceneFile {
    /// The built-in default scene's description (`assets/default.toml`).
    pub fn built_in() -> Result<SceneFile, SceneError> {
        SceneFile::parse(DEFAULT_SCENE_TOML, Path::new("<built-in default.toml>"))
    }
}

/// A path of the scene file, resolved.
enum Asset {
    File(PathBuf),
    Embedded(&'static str, &'static [u8]),
}

fn resolve(
    file: &SceneFile,
    field: &str,
    path: &Path,
    base_dir: &Path,
) -> Result<Asset, SceneError> {
    match path.to_str().and_then(|p| p.strip_prefix(BUILTIN_PREFIX)) {
        Some(name) => embedded_asset(name)
            .map(|(name, bytes)| Asset::Embedded(name, bytes))
            .ok_or_else(|| {
                let known: Vec<&str> = EMBEDDED_ASSETS.iter().map(|(n, _)| *n).collect();
                SceneError::invalid(
                    &file.origin,
                    field,
                    format!(
                        "no built-in asset {name:?} (there are: {})",
                        known.join(", ")
                    ),
                )
            }),
        None => Ok(Asset::File(base_dir.join(path))),
    }
}

/// Moves a model's meshes into the world with the object's transform and applies its
/// material override (which merges the model into one mesh, as it has one material now).
fn place_object(model: Vec<Mesh>, object: &ObjectDesc) -> Vec<Mesh> {
    let transform = Mat4::from_scale_rotation_translation(
        Vec3::splat(object.scale),
        Quat::from_rotation_y(object.rotate_y_deg.to_radians()),
        object.translate,
    );
    let mut meshes = match object.material {
        Some(material) => {
            let mut parts = model.into_iter();
            let merged = parts.next().map(|mut first| {
                parts.for_each(|part| first.append(part));
                first.material = Material::from(material);
                first
            });
            merged.into_iter().collect()
        }
        None => model,
    };
    for mesh in &mut meshes {
        mesh.transform(transform);
        mesh.casts_shadow = object.casts_shadow;
    }
    meshes
}
