//! The scene file (TOML): its schema with the contract's defaults, parsing and validation.
//!
//! Every table denies unknown keys, so a typo is an error that names the key instead of a
//! silently different render. Parsing only checks the shape; [`SceneFile::validate`] checks
//! the values and is run again by [`super::Scene::from_file_desc`], after command-line
//! overrides have edited the description.

use std::path::{Path, PathBuf};

use glam::Vec3;
use serde::Deserialize;

use super::error::{one_line, SceneError};

/// Prefix of a path that names an asset embedded in the binary instead of a file, e.g.
/// `"builtin:spot.glb"`. See [`super::embedded_asset`] for the names.
pub const BUILTIN_PREFIX: &str = "builtin:";

/// A whole scene file. Each table may be left out; it then takes the defaults documented on
/// its struct.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub environment: EnvironmentDesc,
    #[serde(default)]
    pub camera: CameraDesc,
    /// `[[object]]` tables; default: none.
    #[serde(default, rename = "object")]
    pub objects: Vec<ObjectDesc>,
    /// A scene without a `[ground]` table has no ground ([`GroundDesc::absent`]).
    #[serde(default = "GroundDesc::absent")]
    pub ground: GroundDesc,
    #[serde(default)]
    pub render: RenderDesc,
    /// The file this description came from; error messages name it. Not a key of the file.
    #[serde(skip)]
    pub origin: PathBuf,
}

/// `[environment]`: the HDR lat-long map that lights the scene.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvironmentDesc {
    /// `.hdr` or `.exr` file, relative to the scene file. Default: `"builtin:studio.exr"`,
    /// the map embedded in the binary.
    pub path: PathBuf,
    /// Scale applied to the map's radiance. Default 1.0; finite, >= 0.
    pub intensity: f32,
    /// Rotation of the map about +Y in degrees (Mitsuba's sense). Default 0.0; finite.
    pub rotation_deg: f32,
}

impl Default for EnvironmentDesc {
    fn default() -> Self {
        EnvironmentDesc {
            path: PathBuf::from(format!("{BUILTIN_PREFIX}studio.exr")),
            intensity: 1.0,
            rotation_deg: 0.0,
        }
    }
}

/// `[camera]`: a pinhole camera.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraDesc {
    /// Eye position in world space (metres). Default `[0.0, 0.6, 1.6]`.
    pub position: Vec3,
    /// Point looked at. Default `[0.0, 0.35, 0.0]`; must differ from `position`.
    pub target: Vec3,
    /// Up hint. Default `[0.0, 1.0, 0.0]`; must not be parallel to the view direction.
    pub up: Vec3,
    /// Vertical field of view in degrees. Default 40.0; in (0, 180).
    pub fov_y_deg: f32,
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc {
            position: Vec3::new(0.0, 0.6, 1.6),
            target: Vec3::new(0.0, 0.35, 0.0),
            up: Vec3::Y,
            fov_y_deg: 40.0,
        }
    }
}

/// One `[[object]]`: a glTF model placed in the world. The model transform is applied after
/// the glTF's own node transforms: `translate * rotate_y * scale * node`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    /// `.gltf` or `.glb`, relative to the scene file. Required.
    pub path: PathBuf,
    /// Translation in metres. Default `[0, 0, 0]`.
    #[serde(default)]
    pub translate: Vec3,
    /// Rotation about +Y in degrees (counter-clockwise seen from above). Default 0.0.
    #[serde(default)]
    pub rotate_y_deg: f32,
    /// Uniform scale. Default 1.0; finite, > 0.
    #[serde(default = "one")]
    pub scale: f32,
    /// Whether the object casts shadows. Default true.
    #[serde(default = "yes")]
    pub casts_shadow: bool,
    /// `[object.material]`: when present, replaces every material of the model (its textures
    /// included). Default: none, the model's own materials are used.
    #[serde(default)]
    pub material: Option<MaterialDesc>,
}

impl ObjectDesc {
    /// An object at the origin with the model's own materials, as `--model FILE` adds it.
    /// Relative paths are later joined to the scene's base directory, so give a path from
    /// the command line as an absolute one (`std::path::absolute`).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        ObjectDesc {
            path: path.into(),
            translate: Vec3::ZERO,
            rotate_y_deg: 0.0,
            scale: 1.0,
            casts_shadow: true,
            material: None,
        }
    }
}

/// `[object.material]`: glTF metallic-roughness parameters.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MaterialDesc {
    /// Linear RGB base colour. Default `[0.8, 0.8, 0.8]`; each in [0, 1].
    pub base_color: [f32; 3],
    /// Roughness (glossiness = 1 - roughness). Default 1.0; in [0, 1].
    pub roughness: f32,
    /// Metallic (reflectivity). Default 0.0; in [0, 1].
    pub metallic: f32,
    /// Weight of the dielectric specular layer (Schlick Fresnel with F0 = 0.04, times this, as
    /// glTF's KHR_materials_specular). Default 1.0; in [0, 1]; 0 makes a purely Lambertian
    /// surface.
    pub specular: f32,
}

impl Default for MaterialDesc {
    fn default() -> Self {
        MaterialDesc {
            base_color: [0.8, 0.8, 0.8],
            roughness: 1.0,
            metallic: 0.0,
            specular: 1.0,
        }
    }
}

/// `[ground]`: a square plane at `y = height`, centred under the origin, that receives shadows.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroundDesc {
    /// Default true once the table is there; a file without `[ground]` has none.
    pub enabled: bool,
    /// Height of the plane in metres. Default 0.0; finite.
    pub height: f32,
    /// Side of the square in metres. Default 20.0; finite, > 0.
    pub size: f32,
    /// Linear RGB diffuse albedo. Default `[0.5, 0.5, 0.5]`; each in [0, 1].
    pub albedo: [f32; 3],
    /// true: show the environment behind the plane, darkened by the objects' shadows.
    /// Default false.
    pub shadow_catcher: bool,
}

impl GroundDesc {
    /// What a scene file without a `[ground]` table gets: no ground.
    pub fn absent() -> Self {
        GroundDesc {
            enabled: false,
            ..GroundDesc::default()
        }
    }
}

impl Default for GroundDesc {
    fn default() -> Self {
        GroundDesc {
            enabled: true,
            height: 0.0,
            size: 20.0,
            albedo: [0.5, 0.5, 0.5],
            shadow_catcher: false,
        }
    }
}

/// `[render]`: defaults for the command-line options of the same names.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderDesc {
    /// Output width in pixels. Default 256; in [1, 16384].
    pub width: u32,
    /// Output height in pixels. Default 256; in [1, 16384].
    pub height: u32,
    /// Number of directional lights extracted from the map. Default 64; in [1, 4096].
    pub lights: u32,
    /// Light placement method, checked by the lights module. Default `"median-cut"`.
    pub method: String,
    /// Lights dimmer than 1% of the mean light are merged into their nearest neighbour
    /// (`probelight::env::ExtractOptions`). Default true; false keeps every light the method
    /// places (the paper's full grid).
    pub merge_dim_lights: bool,
    /// `"upper"` or `"full"`, checked by the lights module. Default: none, meaning upper when
    /// the ground is enabled, else full.
    pub hemisphere: Option<String>,
    /// Lights per light-batch pass. Default: none (all lights in one pass where the device
    /// allows); in [1, lights].
    pub batch: Option<u32>,
    /// Side of each light's square shadow map in texels. Default 1024; in [16, 16384].
    pub shadow_res: u32,
    /// At most this many shadow maps; lights beyond it share a map with nearby lights
    /// (`probelight::shadows`). Default: none, meaning [`crate::shadows::default_shadow_maps`];
    /// in [1, 4096] (values above the light count give every light its own map).
    pub shadow_maps: Option<u32>,
    /// Shadow level of detail (`probelight::shadows::lod`): simplified casters, and dim maps
    /// at lower resolution. Default true; false draws every map in full, as the paper did.
    pub shadow_lod: bool,
    /// Per-tile culling of the shadow-map lookups (`probelight::passes::light_tiles`): a light
    /// batch looks a map up only in the tiles where it can find a shadow. Default true; false
    /// looks every map up everywhere (the same image, slower; the paper's way).
    pub shadow_culling: bool,
    /// Geometry level of detail (`probelight::scene::lod`): the G-buffer draws a mesh finer
    /// than its pixels as a simplified copy whose surface stays within 0.1 of a sample.
    /// Default true; false draws every triangle, as the paper did.
    pub geometry_lod: bool,
    /// Back-face culling (`probelight::scene::solid`): the G-buffer and the shadow maps draw
    /// only the front faces of a mesh that is closed and wound outward, where they see it from
    /// outside (the same image up to the shadow maps' depth bias, about half the triangles
    /// rasterised). Default true; false draws both sides of every triangle, as the paper did.
    pub back_face_culling: bool,
    /// Coverage (`probelight::passes::coverage`): a pixel on the scene's outline against the
    /// background is weighed by the share of it the geometry covers, counted on a grid of 4 x
    /// 4 per pixel, instead of by the share of its samples (which misses slivers thinner than
    /// a sample spacing: at a horizon or a silhouette against a dark background, the image's
    /// largest errors). Default true.
    pub coverage: bool,
    /// With shadows, a light behind the plane of the triangle under a sample is hidden from
    /// it, whatever the smooth normal says (a ray toward it enters the mesh at once).
    /// Default true; false leaves that to the shadow maps, whose bias lets such light
    /// through. The paper's G-buffer layout has no facet normals: false there in effect.
    pub facet_shadows: bool,
    /// Supersampling factor per axis (1 = off). Default 1; in [1, 16], and
    /// `width * ssaa` and `height * ssaa` at most 16384.
    pub ssaa: u32,
    /// Which supersamples are shaded: `"edges"` (every sample only at silhouettes, creases and
    /// material edges; one per pixel elsewhere) or `"all"`. Default `"edges"`.
    pub ssaa_shading: String,
    /// How shadow maps are filtered: `"pcf"` (comparison taps over a penumbra estimated per
    /// pixel) or `"moments"` (variance shadow maps: filtered once, one tap per lookup).
    /// Default `"pcf"`.
    pub shadow_filter: String,
    /// Scale of the shadow maps' depth bias and normal offset. Default 1 (measured to keep
    /// surfaces free of acne and contact shadows attached); 0 switches the bias off; in
    /// [0, [`MAX_SHADOW_BIAS`]].
    pub shadow_bias: f32,
    /// Exposure `E` of the tone mapping `1 - exp(-E * C)`. Default 1.0; finite, > 0.
    pub exposure: f32,
    /// Glow stage on. Default true.
    pub glow: bool,
    /// Shadow maps on. Default true.
    pub shadows: bool,
    /// Share of the image the glow redistributes, `(1 - s) hdr + s glow`. Default 0.1; in [0, 1].
    pub glow_strength: f32,
    /// Number of glow levels (each half the size of the one before). Default 5; in [1, 8].
    pub glow_levels: u32,
    /// Strength S of the vignette, `C (1 - S r^2)` with r = 1 at a corner. Default 0 (no
    /// vignette pass); in [0, 1].
    pub vignette: f32,
    /// Glossy surfaces reflect the prefiltered environment for lobes narrower than the lights'
    /// spacing. Default true.
    pub reflection: bool,
    /// Exposure from the image's log-average luminance (`exposure` then scales it). Default false.
    pub auto_exposure: bool,
    /// G-buffer layout, `"lean"` (depth, octahedral normals, RGBA8 colour) or `"paper"` (the
    /// paper's four RGBA16F targets), checked by the renderer. Default `"lean"`.
    pub gbuffer: String,
}

impl Default for RenderDesc {
    fn default() -> Self {
        RenderDesc {
            width: 256,
            height: 256,
            lights: 64,
            method: "median-cut".to_owned(),
            merge_dim_lights: true,
            hemisphere: None,
            batch: None,
            shadow_res: 1024,
            shadow_maps: None,
            shadow_lod: true,
            shadow_culling: true,
            geometry_lod: true,
            back_face_culling: true,
            coverage: true,
            facet_shadows: true,
            ssaa: 1,
            ssaa_shading: "edges".to_owned(),
            shadow_filter: "pcf".to_owned(),
            shadow_bias: 1.0,
            exposure: 1.0,
            glow: true,
            shadows: true,
            glow_strength: 0.1,
            glow_levels: 5,
            vignette: 0.0,
            reflection: true,
            auto_exposure: false,
            gbuffer: "lean".to_owned(),
        }
    }
}

/// Largest accepted image side (and supersampled image side), in pixels.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// Largest accepted number of lights.
pub const MAX_LIGHTS: u32 = 4096;
/// Largest accepted scale of the shadow bias (`render.shadow_bias`).
pub const MAX_SHADOW_BIAS: f32 = 16.0;
/// Largest accepted supersampling factor.
pub const MAX_SSAA: u32 = 16;

fn one() -> f32 {
    1.0
}

fn yes() -> bool {
    true
}

impl Default for SceneFile {
    fn default() -> Self {
        SceneFile {
            environment: EnvironmentDesc::default(),
            camera: CameraDesc::default(),
            objects: Vec::new(),
            ground: GroundDesc::absent(),
            render: RenderDesc::default(),
            origin: PathBuf::from("<no file>"),
        }
    }
}

impl SceneFile {
    /// The hemisphere setting with its default applied: `render.hemisphere` when set, else
    /// `"upper"` when the ground is enabled and `"full"` without it.
    pub fn hemisphere(&self) -> &str {
        match &self.render.hemisphere {
            Some(hemisphere) => hemisphere,
            None if self.ground.enabled => "upper",
            None => "full",
        }
    }

    /// Reads and parses (and validates) a scene file.
    pub fn load(path: &Path) -> Result<SceneFile, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_owned(),
            source,
        })?;
        SceneFile::parse(&text, path)
    }

    /// Parses and validates scene-file text; `origin` is the file name used in errors.
    pub fn parse(text: &str, origin: &Path) -> Result<SceneFile, SceneError> {
        let mut file: SceneFile = toml::from_str(text).map_err(|e| {
            let (line, column) = e
                .span()
                .map(|span| line_column(text, span.start))
                .unwrap_or((0, 0));
            SceneError::Syntax {
                path: origin.to_owned(),
                line,
                column,
                message: one_line(e.message()),
            }
        })?;
        file.origin = origin.to_owned();
        file.validate()?;
        Ok(file)
    }
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}
