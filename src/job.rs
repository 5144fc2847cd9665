//! A render job: a scene file (or the built-in default) with command-line overrides applied,
//! its environment map loaded and turned into lights, and the frame settings resolved. This is
//! what `probelight render`, `bench` and the tests run.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Result};

use crate::env::{
    extract_lights_with, EnvMap, ExtractOptions, Hemisphere, Light, LightPosition, LightSet,
    Method, Partition,
};

use crate::frame::{FrameSettings, Output, SsaaShading};
use crate::passes::gbuffer::GBufferLayout;
use crate::passes::glow::GlowSettings;
use crate::passes::shadow_moments::ShadowFilter;
use crate::renderer::{Renderer, SceneGpu, SceneInputs};
use crate::scene::{EnvironmentSource, ObjectDesc, Scene, SceneFile, MAX_SHADOW_BIAS};
use crate::shadows::default_shadow_maps;

/// Options that override the scene file (the contract's shared options). `None` = keep.
#[derive(Clone, Debug, Default)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct Overrides {
    /// Environment map (.hdr or .exr).
    #[cfg_attr(feature = "cli", arg(long, value_name = "FILE"))]
    pub env: Option<PathBuf>,
    /// glTF 2.0 model (.gltf/.glb); repeatable; replaces the scene's objects.
    #[cfg_attr(feature = "cli", arg(long = "model", value_name = "FILE"))]
    pub models: Vec<PathBuf>,
    /// Number of lights.
    #[cfg_attr(feature = "cli", arg(long))]
    pub lights: Option<u32>,
    /// Light placement: uniform (the paper's grid), median-cut, or the others `lights --help` lists.
    #[cfg_attr(feature = "cli", arg(long))]
    pub method: Option<String>,
    /// Where lights may be placed: upper or full (default: upper with a ground plane).
    #[cfg_attr(feature = "cli", arg(long))]
    pub hemisphere: Option<String>,
    /// Lights per light-batch pass (the paper used 4; default: all in one pass).
    #[cfg_attr(feature = "cli", arg(long))]
    pub batch: Option<u32>,
    /// G-buffer layout: lean (default) or paper (the paper's four RGBA16F targets).
    #[cfg_attr(feature = "cli", arg(long))]
    pub gbuffer: Option<String>,
    /// Shadow-map size in texels.
    #[cfg_attr(feature = "cli", arg(long = "shadow-res"))]
    pub shadow_res: Option<u32>,
    /// At most this many shadow maps; dim lights share a map with their neighbours (default:
    /// see `render.shadow_maps`; a number >= --lights gives every light its own).
    #[cfg_attr(feature = "cli", arg(long = "shadow-maps"))]
    pub shadow_maps: Option<u32>,
    #[cfg_attr(feature = "cli", arg(long))]
    pub width: Option<u32>,
    #[cfg_attr(feature = "cli", arg(long))]
    pub height: Option<u32>,
    /// Supersampling factor (1 = off).
    #[cfg_attr(feature = "cli", arg(long))]
    pub ssaa: Option<u32>,
    /// Which supersamples are shaded: edges (default: every sample only where a pixel spans
    /// a silhouette, crease or material edge) or all.
    #[cfg_attr(feature = "cli", arg(long = "ssaa-shading", value_name = "edges|all"))]
    pub ssaa_shading: Option<String>,
    /// Shadow-map filtering: pcf (default: comparison taps over a penumbra estimated per
    /// pixel) or moments (variance shadow maps, filtered once; one tap per lookup).
    #[cfg_attr(
        feature = "cli",
        arg(long = "shadow-filter", value_name = "pcf|moments")
    )]
    pub shadow_filter: Option<String>,
    /// Scale of the shadow maps' depth bias and normal offset (default 1; 0 switches the bias
    /// off and shows the acne it prevents; at most 16).
    #[cfg_attr(
        feature = "cli",
        arg(
            long = "shadow-bias",
            value_name = "SCALE",
            allow_negative_numbers = true
        )
    )]
    pub shadow_bias: Option<f32>,
    /// Exposure E of the tone mapping C = 1 - exp(-E * C0).
    #[cfg_attr(feature = "cli", arg(long))]
    pub exposure: Option<f32>,
    /// Share of the image the glow redistributes (0..1).
    #[cfg_attr(feature = "cli", arg(long))]
    pub glow_strength: Option<f32>,
    /// Number of glow levels (1..8).
    #[cfg_attr(feature = "cli", arg(long))]
    pub glow_levels: Option<u32>,
    /// Exposure from the image's log-average luminance, scaled by --exposure.
    #[cfg_attr(feature = "cli", arg(long))]
    pub auto_exposure: bool,
    /// Darken the image toward the corners, C (1 - S r^2) with r = 1 at a corner (0..1;
    /// default 0: no vignette pass).
    #[cfg_attr(
        feature = "cli",
        arg(long, value_name = "S", allow_negative_numbers = true)
    )]
    pub vignette: Option<f32>,
    /// Switch glow off (its passes are then not in the graph).
    #[cfg_attr(feature = "cli", arg(long = "no-glow"))]
    pub no_glow: bool,
    /// Let the lights carry every specular lobe (no environment reflection on glossy surfaces).
    #[cfg_attr(feature = "cli", arg(long = "no-reflection"))]
    pub no_reflection: bool,
    /// Switch shadows off (no shadow pass in the graph).
    #[cfg_attr(feature = "cli", arg(long = "no-shadows"))]
    pub no_shadows: bool,
    /// Every shadow map at full resolution with every caster triangle (no shadow level of detail).
    #[cfg_attr(feature = "cli", arg(long = "no-shadow-lod"))]
    pub no_shadow_lod: bool,
    /// Look every shadow map up at every pixel (no per-tile culling of the maps that can only say "lit"; the image is the same)
    #[cfg_attr(feature = "cli", arg(long = "no-shadow-culling"))]
    pub no_shadow_culling: bool,
    /// Draw every triangle into the G-buffer (no geometry level of detail for meshes finer than their pixels)
    #[cfg_attr(feature = "cli", arg(long = "no-geometry-lod"))]
    pub no_geometry_lod: bool,
    /// Draw both sides of every triangle (no culling of the back faces of closed, outward-wound meshes seen from outside; the same image up to the shadow maps' depth bias at a caster's outline)
    #[cfg_attr(feature = "cli", arg(long = "no-back-face-culling"))]
    pub no_back_face_culling: bool,
    /// Weigh a pixel on the scene's outline against the background by the share of its samples that hit geometry (no coverage pass counting that share on a 4 x 4 grid per pixel)
    #[cfg_attr(feature = "cli", arg(long = "no-coverage"))]
    pub no_coverage: bool,
    /// Let the smooth normal alone decide which lights a surface faces: no light hidden by the facet under a sample (the shadow maps' bias lets such light through on coarse meshes)
    #[cfg_attr(feature = "cli", arg(long = "no-facet-shadows"))]
    pub no_facet_shadows: bool,
    /// Keep every light the method places, also those of black regions (the paper's full grid).
    #[cfg_attr(feature = "cli", arg(long))]
    pub keep_dim_lights: bool,
}

impl Overrides {
    /// Applies the overrides to a scene description (paths stay as given: relative to the
    /// current directory, so they are made absolute here).
    pub fn apply(&self, file: &mut SceneFile) -> Result<()> {
        let cwd = std::env::current_dir()?;
        if let Some(env) = &self.env {
            file.environment.path = cwd.join(env);
        }
        if !self.models.is_empty() {
            file.objects = self
                .models
                .iter()
                .map(|m| ObjectDesc::new(cwd.join(m)))
                .collect();
        }
        let r = &mut file.render;
        if let Some(v) = self.lights {
            r.lights = v;
        }
        if let Some(v) = &self.method {
            r.method = v.clone();
        }
        if let Some(v) = &self.hemisphere {
            r.hemisphere = Some(v.clone());
        }
        if let Some(v) = self.batch {
            r.batch = Some(v);
        }
        if let Some(v) = &self.gbuffer {
            r.gbuffer = v.clone();
        }
        if let Some(v) = self.shadow_res {
            r.shadow_res = v;
        }
        if let Some(v) = self.shadow_maps {
            if v == 0 {
                anyhow::bail!("--shadow-maps: expected at least 1 shadow map, got 0");
            }
            r.shadow_maps = Some(v);
        }
        if let Some(v) = self.width {
            r.width = v;
        }
        if let Some(v) = self.height {
            r.height = v;
        }
        if let Some(v) = self.ssaa {
            r.ssaa = v;
        }
        if let Some(v) = &self.ssaa_shading {
            r.ssaa_shading = v.clone();
        }
        if let Some(v) = &self.shadow_filter {
            r.shadow_filter = v.clone();
        }
        if let Some(v) = self.shadow_bias {
            if !(0.0..=MAX_SHADOW_BIAS).contains(&v) {
                anyhow::bail!("--shadow-bias: expected a scale in [0, {MAX_SHADOW_BIAS}], got {v}");
            }
            r.shadow_bias = v;
        }
        if let Some(v) = self.exposure {
            r.exposure = v;
        }
        if let Some(v) = self.glow_strength {
            r.glow_strength = v;
        }
        if let Some(v) = self.glow_levels {
            r.glow_levels = v;
        }
        if let Some(v) = self.vignette {
            if !(0.0..=1.0).contains(&v) {
                anyhow::bail!("--vignette: expected a strength in [0, 1], got {v}");
            }
            r.vignette = v;
        }
        if self.auto_exposure {
            r.auto_exposure = true;
        }
        if self.no_glow {
            r.glow = false;
        }
        if self.no_reflection {
            r.reflection = false;
        }
        if self.no_shadows {
            r.shadows = false;
        }
        if self.no_shadow_lod {
            r.shadow_lod = false;
        }
        if self.no_shadow_culling {
            r.shadow_culling = false;
        }
        if self.no_geometry_lod {
            r.geometry_lod = false;
        }
        if self.no_back_face_culling {
            r.back_face_culling = false;
        }
        if self.no_coverage {
            r.coverage = false;
        }
        if self.no_facet_shadows {
            r.facet_shadows = false;
        }
        if self.keep_dim_lights {
            r.merge_dim_lights = false;
        }
        Ok(())
    }
}

/// Memory the shadow maps of one light batch may take when `--batch` is not given.
pub const SHADOW_BATCH_BUDGET_BYTES: u64 = 512 << 20;

/// All lights in one pass where their `map_count` shadow maps (of `texel_bytes` per texel:
/// `ShadowFilter::batch_texel_bytes`) fit [`SHADOW_BATCH_BUDGET_BYTES`]; else the largest
/// batch whose share of the maps fits (each batch's maps then reuse the previous batch's
/// memory). One pass is also the most accurate: every pass rounds the fp16 sum.
pub fn default_batch(
    light_count: u32,
    map_count: u32,
    shadow_resolution: u32,
    texel_bytes: u64,
) -> u32 {
    let light_count = u64::from(light_count.max(1));
    let map_count = u64::from(map_count.max(1)).min(light_count);
    let bytes_per_map = u64::from(shadow_resolution).pow(2) * texel_bytes;
    let fitting_maps = (SHADOW_BATCH_BUDGET_BYTES / bytes_per_map.max(1)).max(1);
    let lights_per_map = light_count / map_count;
    (fitting_maps * lights_per_map).clamp(1, light_count) as u32
}

/// Everything a frame needs, on the CPU.
pub struct Job {
    pub scene: Scene,
    pub environment: EnvMap,
    pub lights: LightSet,
    pub method: Method,
    pub hemisphere: Hemisphere,
}

/// How the scene places lights: its render settings, and the band under the horizon that
/// its objects see past a finite ground.
fn extract_options(scene: &Scene, position: LightPosition) -> ExtractOptions {
    ExtractOptions {
        dim_fraction: if scene.file.render.merge_dim_lights {
            ExtractOptions::default().dim_fraction
        } else {
            0.0
        },
        below_horizon: f64::from(scene.horizon_band()),
        position,
    }
}

impl Job {
    /// Extracts `n` lights from `map` with this job's hemisphere and settings, by `method`,
    /// each at `position` in its region.
    pub fn extract_lights(
        &self,
        map: &EnvMap,
        n: usize,
        method: Method,
        position: LightPosition,
    ) -> LightSet {
        let options = extract_options(&self.scene, position);
        extract_lights_with(map, n, method, self.hemisphere, &options)
    }

    /// The partition of the job's map that its lights were placed on (median cut or variance
    /// minimisation; the uniform grid is partitioned as median cut).
    pub fn partition(&self) -> Partition {
        let options = extract_options(&self.scene, LightPosition::Centroid);
        let n = self.scene.file.render.lights as usize;
        Partition::new(&self.environment, n, self.method, self.hemisphere, &options)
    }

    /// Loads `scene_path` (or the built-in default scene), applies `overrides`, loads the map
    /// and extracts the lights.
    pub fn prepare(scene_path: Option<&Path>, overrides: &Overrides) -> Result<Job> {
        let (mut file, base_dir) = match scene_path {
            Some(path) => (
                SceneFile::load(path)?,
                path.parent().map(Path::to_path_buf).unwrap_or_default(),
            ),
            None => (SceneFile::built_in()?, PathBuf::from(".")),
        };
        overrides.apply(&mut file)?;
        let mut scene = Scene::from_file_desc(file, &base_dir)?;
        // `--model` alone: the built-in camera and ground suit only the built-in spot.
        if scene_path.is_none() && !overrides.models.is_empty() {
            scene.frame_objects();
        }
        Job::from_scene(scene)
    }

    pub fn from_scene(scene: Scene) -> Result<Job> {
        let render = &scene.file.render;
        let origin = scene.file.origin.display().to_string();
        let method: Method = render
            .method
            .parse()
            .map_err(|e| anyhow!("{origin}: render.method: {e}"))?;
        let hemisphere: Hemisphere = scene
            .file
            .hemisphere()
            .parse()
            .map_err(|e| anyhow!("{origin}: render.hemisphere: {e}"))?;
        let map = match &scene.environment {
            EnvironmentSource::File(path) => {
                let (map, report) = EnvMap::load(path)?;
                if !report.is_clean() {
                    log::warn!("{}: {report}", path.display());
                }
                map
            }
            // The built-in map's cleaning is known and documented: no warning on every run.
            EnvironmentSource::Embedded { name, bytes } => {
                let (map, report) = EnvMap::from_bytes(bytes, name)?;
                log::info!("{name}: {report}");
                map
            }
        };
        let env = &scene.file.environment;
        let map = map.scaled(env.intensity).rotated_y(env.rotation_deg);
        let options = extract_options(&scene, LightPosition::Centroid);
        let lights =
            extract_lights_with(&map, render.lights as usize, method, hemisphere, &options);
        Ok(Job {
            scene,
            environment: map,
            lights,
            method,
            hemisphere,
        })
    }

    /// The frame settings of this job, for `output`.
    pub fn settings(&self, output: Output) -> Result<FrameSettings> {
        let r = &self.scene.file.render;
        let light_count = self.lights.lights.len() as u32;
        let gbuffer = r.gbuffer.parse::<GBufferLayout>().map_err(|_| {
            anyhow!(
                "{}: render.gbuffer: expected lean or paper, got '{}'",
                self.scene.file.origin.display(),
                r.gbuffer
            )
        })?;
        let shadow_maps = r
            .shadow_maps
            .unwrap_or_else(|| default_shadow_maps(light_count))
            .min(light_count.max(1));
        let ssaa_shading: SsaaShading = r.ssaa_shading.parse().map_err(|e| {
            anyhow!(
                "{}: render.ssaa_shading (--ssaa-shading): {e}",
                self.scene.file.origin.display()
            )
        })?;
        let shadow_filter: ShadowFilter = r.shadow_filter.parse().map_err(|e| {
            anyhow!(
                "{}: render.shadow_filter (--shadow-filter): {e}",
                self.scene.file.origin.display()
            )
        })?;
        Ok(FrameSettings {
            ssaa_shading,
            shadow_filter,
            gbuffer,
            width: r.width,
            height: r.height,
            batch: r.batch.unwrap_or_else(|| {
                let texel_bytes = shadow_filter.batch_texel_bytes();
                default_batch(light_count, shadow_maps, r.shadow_res, texel_bytes)
            }),
            shadows: r.shadows,
            shadow_culling: r.shadow_culling,
            geometry_lod: r.geometry_lod,
            back_face_culling: r.back_face_culling,
            coverage: r.coverage,
            shadow_resolution: r.shadow_res,
            shadow_maps,
            exposure: r.exposure,
            ssaa: r.ssaa,
            glow: r.glow.then(|| GlowSettings {
                strength: r.glow_strength,
                levels: r.glow_levels,
                ..GlowSettings::default()
            }),
            vignette: (r.vignette > 0.0).then_some(r.vignette),
            auto_exposure: r.auto_exposure,
            output,
            alias_transients: true,
            poison_transients: None,
            pipeline_statistics: false,
            debug_view: None,
        })
    }

    /// The camera's view-projection for the output's aspect ratio.
    pub fn view_projection(&self, settings: &FrameSettings) -> glam::Mat4 {
        let aspect = settings.width as f32 / settings.height as f32;
        let (near, far) = self.scene.depth_range();
        self.scene.camera.view_projection(aspect, near, far)
    }

    /// Uploads the scene for `renderer`; the camera uses the output's aspect ratio.
    pub fn upload(&self, renderer: &Renderer, settings: &FrameSettings) -> Result<SceneGpu> {
        let view_proj = self.view_projection(settings);
        SceneGpu::upload(
            renderer,
            &self.scene_inputs(settings, &self.lights.lights, view_proj),
        )
    }

    /// What the GPU scene is built from, with `lights` and the camera's `view_proj` (which
    /// may differ from the job's own: accumulated frames jitter both).
    pub fn scene_inputs<'a>(
        &'a self,
        settings: &FrameSettings,
        lights: &'a [Light],
        view_proj: glam::Mat4,
    ) -> SceneInputs<'a> {
        let scene = &self.scene;
        let ground = &scene.file.ground;
        SceneInputs {
            meshes: &scene.meshes,
            environment: &self.environment,
            lights,
            view_proj,
            camera_position: scene.camera.position,
            ground: scene.ground_plane(),
            shadow_catcher: ground.enabled && ground.shadow_catcher,
            environment_reflection: scene.file.render.reflection,
            facet_shadows: scene.file.render.facet_shadows,
            light_cap: self.lights.cap,
            shadow_resolution: settings.shadow_resolution,
            shadow_maps: settings.shadow_maps,
            shadow_lod: scene.file.render.shadow_lod,
            // At most 2: the shadow pass clears the margin a lookup of that radius reads
            // (`passes::shadow::LOOKUP_REACH_TEXELS`).
            pcf_radius: 1,
            shadow_filter: settings.shadow_filter,
            shadow_bias: scene.file.render.shadow_bias,
            caster_bounds: scene.object_bounds(),
            receiver_bounds: scene.bounds,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::default_batch;

    #[test]
    fn default_batch_keeps_a_batch_of_shadow_maps_under_the_budget() {
        assert_eq!(default_batch(64, 64, 1024, 2), 64); // 128 MiB: one pass
        assert_eq!(default_batch(1024, 1024, 1024, 2), 256); // 2 GiB in all: 4 passes of 512 MiB
        assert_eq!(default_batch(1024, 16384, 16384, 2), 1); // one 512 MiB map per pass
        assert_eq!(default_batch(0, 0, 1024, 2), 1);
        // Moments take 18 bytes per texel while a batch runs: 64 maps of 1024^2 need 1152 MiB.
        assert_eq!(default_batch(64, 64, 1024, 18), 28);
        // Shared maps: 1024 lights on 32 maps of 1024^2 (64 MiB) fit one pass.
        assert_eq!(default_batch(1024, 32, 1024, 2), 1024);
        assert_eq!(default_batch(1024, 32, 16384, 2), 32); // one map (of 32 lights) per pass
    }
}
