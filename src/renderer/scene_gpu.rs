//! A scene's data on the GPU: meshes, textures, the environment map and its reflection chain,
//! the lights sorted by the shadow map they share, and the per-frame constants.

use std::ops::Range;

use anyhow::{Context as _, Result};
use ash::vk;
use glam::{Mat4, Vec2, Vec3};

use super::gpu_lights::{
    gpu_lights, light_spacing, reflects_environment, summarize, upward_irradiance, LightCopy,
    ShadowMapSummary,
};
use super::Renderer;
use crate::env::{EnvMap, Light, PolarCap, Tails};
use crate::passes::shadow_moments::ShadowFilter;
use crate::passes::{
    FrameBindings, FrameData, GpuLight, GpuShadowMap, MaterialConstants, MeshDraw,
};
use crate::scene::lod::{self as mesh_lod, LodLevel};
use crate::scene::solid::{is_outward_solid, seen_from_outside};
use crate::scene::{Aabb, GroundPlane, Mesh, Texture, WrapMode};
use crate::shadows::cells::{nearest_caster_depths, CasterBoxes};
use crate::shadows::lod;
use crate::vk::{Buffer, Context, Image, FRAMES_IN_FLIGHT};

/// The light batch's normal offset at `render.shadow_bias = 1`, in shadow texels (scaled in
/// the shader by the surface's slope to the light, 0.5-1.5x).
const NORMAL_OFFSET_TEXELS: f32 = 1.5;

/// Texels (16 bytes each) of one `GpuShadowMap` record in the shadow-map texel buffer.
const SHADOW_MAP_TEXELS: u32 = (std::mem::size_of::<GpuShadowMap>() / 16) as u32;

/// A scene's meshes, lights, environment and per-frame constants on the GPU.
pub struct SceneGpu {
    buffers: Vec<Buffer>,
    textures: Vec<Image>,
    /// One per texture, with the texture's wrap modes.
    samplers: Vec<vk::Sampler>,
    environment: Image,
    reflected_environment: Image,
    /// One copy of the frame data and of the lights per frame in flight
    /// (`crate::vk::FRAMES_IN_FLIGHT`): the window writes the next frame's camera and lights
    /// while the GPU still reads the last frame's.
    frames: Vec<Buffer>,
    light_copies: Vec<LightCopy>,
    /// The copy this frame writes and binds.
    frame_copy: usize,
    /// Which frame of an accumulated mean the frame data is for (`set_jitter`).
    accumulated_frame: u32,
    frame_data: FrameData,
    /// The lights sorted by map, and the maps, as the GPU reads them (each copy is written
    /// from these when it is next used).
    lights: Vec<GpuLight>,
    shadow_maps: Vec<GpuShadowMap>,
    /// For each light (in the order of the lights buffer), the index of its shadow map.
    map_of_light: Vec<u32>,
    /// Boxes around the casters as the shadow pass draws them, and from them each map's grid
    /// of its casters' nearest depths (`crate::shadows::cells`), written after the maps.
    caster_boxes: CasterBoxes,
    caster_cells: Vec<f32>,
    /// `SceneInputs::shadow_bias`, for the shadow pass's raster bias.
    shadow_bias: f32,
    /// Whether a drawn surface reflects the environment (`FrameBindings::reflection_shadows`).
    reflection_shadows: bool,
    pub draws: Vec<MeshDraw>,
    /// Per draw, its mesh's bounds and G-buffer copies (`gbuffer_draws`).
    draw_levels: Vec<(Aabb, Vec<LodLevel>)>,
    pub light_count: u32,
    pub shadow_map_count: u32,
    /// Changes whenever the lights (and with them the shadow maps) are replaced: the key a
    /// kept shadow map is checked against (`passes::shadow::ShadowCache`).
    pub shadow_generation: u64,
}

/// What the GPU scene is built from.
pub struct SceneInputs<'a> {
    pub meshes: &'a [Mesh],
    pub environment: &'a EnvMap,
    pub lights: &'a [Light],
    pub view_proj: Mat4,
    pub camera_position: Vec3,
    pub ground: Option<GroundPlane>,
    /// The ground shows the environment behind it, darkened by shadows (differential rendering).
    pub shadow_catcher: bool,
    /// Glossy lobes narrower than the lights' spacing reflect the prefiltered environment.
    pub environment_reflection: bool,
    /// A light behind the facet under a sample is hidden from it (`render.facet_shadows`).
    pub facet_shadows: bool,
    /// The directions the lights were spread over (`LightSet::cap`): their spacing, and with
    /// a ground what the objects' reflections can see.
    pub light_cap: PolarCap,
    pub shadow_resolution: u32,
    /// At most this many shadow maps: lights beyond it share maps (`crate::shadows`).
    pub shadow_maps: u32,
    /// Simplified casters and dim maps at lower resolution (`crate::shadows::lod`).
    pub shadow_lod: bool,
    pub pcf_radius: u32,
    pub shadow_filter: ShadowFilter,
    /// Scale of the shadow maps' depth bias and normal offset (`render.shadow_bias`; 1 is
    /// the measured default, 0 shows acne).
    pub shadow_bias: f32,
    /// Bounds of everything that casts shadows, and of everything that receives them.
    pub caster_bounds: Aabb,
    pub receiver_bounds: Aabb,
}

impl SceneGpu {
    pub fn upload(renderer: &Renderer, inputs: &SceneInputs) -> Result<Self> {
        let ctx = &renderer.ctx;
        let mut gpu = SceneGpu {
            buffers: Vec::new(),
            textures: Vec::new(),
            samplers: Vec::new(),
            environment: upload_environment(
                ctx,
                "environment",
                std::slice::from_ref(inputs.environment),
                None,
            )?,
            reflected_environment: {
                let started = std::time::Instant::now();
                let chain = match inputs.ground {
                    Some(_) => inputs
                        .environment
                        .only_within(inputs.light_cap)
                        .glossy_chain(Tails::AboveHorizon),
                    None => inputs.environment.glossy_chain(Tails::WholeSphere),
                };
                log::debug!(
                    "the glossy chain in {:.0} ms",
                    started.elapsed().as_secs_f64() * 1e3
                );
                upload_environment(
                    ctx,
                    "reflected environment",
                    &chain.levels,
                    Some(&chain.centre_share),
                )?
            },
            frames: (0..FRAMES_IN_FLIGHT)
                .map(|_| {
                    Buffer::with_data(
                        ctx,
                        "frame",
                        &[0; std::mem::size_of::<FrameData>()],
                        vk::BufferUsageFlags::UNIFORM_BUFFER,
                    )
                })
                .collect::<Result<_>>()?,
            light_copies: (0..FRAMES_IN_FLIGHT)
                .map(|_| LightCopy::new(ctx))
                .collect::<Result<_>>()?,
            frame_copy: 0,
            accumulated_frame: 0,
            frame_data: bytemuck::Zeroable::zeroed(),
            lights: Vec::new(),
            shadow_maps: Vec::new(),
            map_of_light: Vec::new(),
            caster_boxes: CasterBoxes::default(),
            caster_cells: Vec::new(),
            shadow_bias: inputs.shadow_bias,
            reflection_shadows: false,
            draws: Vec::new(),
            draw_levels: Vec::new(),
            light_count: inputs.lights.len() as u32,
            shadow_map_count: 0,
            shadow_generation: 0,
        };
        if let Err(e) = gpu.fill(renderer, inputs) {
            gpu.destroy(ctx);
            return Err(e);
        }
        Ok(gpu)
    }

    /// A buffer holding `bytes`, owned by `self.buffers` as soon as it exists (a failed upload
    /// later leaks none).
    fn own_buffer(
        &mut self,
        ctx: &Context,
        name: &str,
        bytes: &[u8],
        usage: vk::BufferUsageFlags,
    ) -> Result<vk::Buffer> {
        let buffer = Buffer::with_data(ctx, name, bytes, usage)?;
        let handle = buffer.buffer;
        self.buffers.push(buffer);
        Ok(handle)
    }

    fn fill(&mut self, renderer: &Renderer, inputs: &SceneInputs) -> Result<()> {
        let ctx = &renderer.ctx;
        // Without level of detail the casters are only merged by position (no error allowed).
        let caster_error = lod::caster_error(
            &inputs.caster_bounds,
            inputs.shadow_resolution,
            inputs.shadow_lod,
        );
        let mut casters = Vec::new();
        for mesh in inputs.meshes {
            let vertices = interleave(mesh);
            let vertex_buffer = self.own_buffer(
                ctx,
                &format!("{} vertices", mesh.name),
                bytemuck::cast_slice(&vertices),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?;
            // The mesh's indices, then those of its simplified copies for the G-buffer.
            let started = std::time::Instant::now();
            let (indices, levels) = mesh_lod::lod_chain(mesh);
            log::debug!(
                "{}: G-buffer copies (triangles, error in mm, a solid) {:?} in {:.0} ms",
                mesh.name,
                levels
                    .iter()
                    .map(|l| (l.index_count / 3, (l.error * 1e4).round() / 10.0, l.solid))
                    .collect::<Vec<_>>(),
                started.elapsed().as_secs_f64() * 1e3
            );
            let index_buffer = self.own_buffer(
                ctx,
                &format!("{} indices", mesh.name),
                bytemuck::cast_slice(&indices),
                vk::BufferUsageFlags::INDEX_BUFFER,
            )?;
            // Shadow maps draw a simplified copy (`shadows::lod`); meshes that cast none, none.
            let (shadow_vertices, shadow_indices, shadow_index_count, caster_solid) =
                if mesh.casts_shadow && !mesh.indices.is_empty() {
                    let caster = lod::caster_geometry(mesh, caster_error);
                    let solid = is_outward_solid(&caster.positions, &caster.indices);
                    log::debug!(
                        "{}: {} of {} triangles drawn into the shadow maps{}",
                        mesh.name,
                        caster.indices.len() / 3,
                        mesh.triangle_count(),
                        if solid { ", a solid" } else { "" }
                    );
                    let positions = self.own_buffer(
                        ctx,
                        &format!("{} caster positions", mesh.name),
                        bytemuck::cast_slice(&caster.positions),
                        vk::BufferUsageFlags::VERTEX_BUFFER,
                    )?;
                    let indices = self.own_buffer(
                        ctx,
                        &format!("{} caster indices", mesh.name),
                        bytemuck::cast_slice(&caster.indices),
                        vk::BufferUsageFlags::INDEX_BUFFER,
                    )?;
                    let drawn = (positions, indices, caster.indices.len() as u32, solid);
                    casters.push(caster);
                    drawn
                } else {
                    (vertex_buffer, index_buffer, 0, false)
                };
            let (texture, texture_sampler) = match &mesh.material.base_color_texture {
                Some(t) => {
                    let image = Image::with_data(
                        ctx,
                        &format!("{} base colour", mesh.name),
                        vk::Format::R8G8B8A8_SRGB,
                        vk::Extent2D {
                            width: t.width,
                            height: t.height,
                        },
                        &t.rgba8,
                    )
                    .with_context(|| format!("uploading the texture of {}", mesh.name))?;
                    let view = image.view;
                    self.textures.push(image);
                    let sampler = texture_sampler(ctx, t)?;
                    self.samplers.push(sampler);
                    (view, sampler)
                }
                None => (renderer.white_texture(), renderer.samplers.linear),
            };
            let m = &mesh.material;
            self.draw_levels.push((mesh.bounds, levels));
            self.draws.push(MeshDraw {
                vertices: vertex_buffer,
                indices: index_buffer,
                first_index: 0,
                index_count: mesh.indices.len() as u32,
                shadow_vertices,
                shadow_indices,
                shadow_index_count,
                material: MaterialConstants {
                    base_color: m.base_color,
                    roughness: m.roughness,
                    metallic: m.metallic,
                    specular: if mesh.is_ground && inputs.shadow_catcher {
                        crate::passes::SHADOW_CATCHER
                    } else {
                        m.specular
                    },
                    has_texture: if m.base_color_texture.is_some() {
                        1.0
                    } else {
                        0.0
                    },
                },
                texture,
                texture_sampler,
                casts_shadow: mesh.casts_shadow,
                // Set per frame, by the camera (`gbuffer_draws`).
                cull_back_faces: false,
                // Whether the casters could be culled; the frame's `shadow_draws` decide.
                cull_shadow_back_faces: caster_solid,
                reflects_environment: false, // set with the lights (`update_reflection_shadows`)
            });
        }
        let drawn: Vec<_> = casters
            .iter()
            .map(|c| (c.positions.as_slice(), c.indices.as_slice()))
            .collect();
        self.caster_boxes = CasterBoxes::of(&drawn);
        self.set_lights(ctx, inputs)
    }

    /// Replaces the lights (and their shadow maps) and rewrites the frame data from `inputs`;
    /// meshes and textures stay. Writes the current copy (see [`SceneGpu::use_frame_copy`]):
    /// the GPU must not be using it, while the other frame in flight keeps reading its own.
    pub fn set_lights(&mut self, ctx: &Context, inputs: &SceneInputs) -> Result<()> {
        static GENERATION: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        self.shadow_generation = GENERATION.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.light_count = inputs.lights.len() as u32;
        let (lights, shadow_maps, map_of_light) = gpu_lights(inputs);
        self.shadow_map_count = shadow_maps.len() as u32;
        self.lights = lights;
        let boxes = self.caster_boxes.for_maps(shadow_maps.len());
        self.caster_cells = shadow_maps
            .iter()
            .flat_map(|m| nearest_caster_depths(m.view_proj(), boxes))
            .collect();
        self.shadow_maps = shadow_maps;
        self.map_of_light = map_of_light;
        self.shadow_bias = inputs.shadow_bias;
        let spacing = light_spacing(inputs.lights.len(), inputs.light_cap.solid_angle() as f32);
        let frame = FrameData {
            view_proj: inputs.view_proj.to_cols_array_2d(),
            inv_view_proj: inputs.view_proj.inverse().to_cols_array_2d(),
            camera_pos: inputs.camera_position.extend(1.0).to_array(),
            ground: match inputs.ground {
                Some(ground) => [ground.height, 1.0, ground.half_size, 0.0],
                None => [0.0; 4],
            },
            shadow_filter: [
                inputs.pcf_radius,
                inputs.shadow_filter as u32,
                inputs.lights.len() as u32,
                0,
            ],
            shadow: [
                NORMAL_OFFSET_TEXELS * inputs.shadow_bias,
                inputs.shadow_resolution as f32,
                if inputs.facet_shadows { 1.0 } else { 0.0 },
                0.0,
            ],
            catcher: upward_irradiance(&self.lights),
            reflection: [
                spacing,
                inputs.environment.mip_chain_len() as f32,
                inputs.environment.height as f32,
                if inputs.environment_reflection {
                    1.0
                } else {
                    0.0
                },
            ],
            jitter: [0.0; 4],
        };
        self.frame_data = frame;
        self.accumulated_frame = 0;
        self.update_reflection_shadows();
        self.write_frame_data();
        self.write_lights(ctx)
    }

    /// Switches the environment reflection and the facets' shadows (`SceneInputs`'s
    /// `environment_reflection` and `facet_shadows`) without touching the lights: their shadow
    /// maps stay valid (the GPU must not be using the current copy of the frame data).
    pub fn set_switches(&mut self, environment_reflection: bool, facet_shadows: bool) {
        self.frame_data.reflection[3] = if environment_reflection { 1.0 } else { 0.0 };
        self.frame_data.shadow[2] = if facet_shadows { 1.0 } else { 0.0 };
        self.update_reflection_shadows();
        self.write_frame_data();
    }

    /// Which drawn surfaces reflect the environment under the frame data's lights and
    /// reflection switch (`MeshDraw::reflects_environment`), and whether any does
    /// (`FrameBindings::reflection_shadows`). A shadow catcher reflects nothing.
    fn update_reflection_shadows(&mut self) {
        let [spacing, _, _, reflection] = self.frame_data.reflection;
        for draw in &mut self.draws {
            let material = &draw.material;
            draw.reflects_environment = reflection > 0.5
                && material.specular != crate::passes::SHADOW_CATCHER
                && reflects_environment(material.roughness, spacing);
        }
        self.reflection_shadows = self.draws.iter().any(|draw| draw.reflects_environment);
    }

    /// Brings the current copy of the lights up to date (their generation).
    fn write_lights(&mut self, ctx: &Context) -> Result<()> {
        let copy = &mut self.light_copies[self.frame_copy];
        if copy.generation == self.shadow_generation {
            return Ok(());
        }
        if !self.lights.is_empty() {
            let lights = bytemuck::cast_slice(&self.lights);
            copy.lights.overwrite(ctx, "lights", lights)?;
        }
        if !self.shadow_maps.is_empty() {
            let mut maps: Vec<u8> = bytemuck::cast_slice(&self.shadow_maps).to_vec();
            maps.extend_from_slice(bytemuck::cast_slice(&self.caster_cells));
            // A map's grid is not a whole number of texels: the last texel is padded.
            maps.resize(maps.len().next_multiple_of(16), 0);
            copy.shadow_maps.overwrite(ctx, "shadow maps", &maps)?;
        }
        copy.generation = self.shadow_generation;
        Ok(())
    }

    fn write_frame_data(&mut self) {
        let bytes = bytemuck::bytes_of(&self.frame_data);
        self.frames[self.frame_copy].mapped_mut()[..bytes.len()].copy_from_slice(bytes);
    }

    /// Makes copy `copy` (mod `FRAMES_IN_FLIGHT`) of the frame data and the lights the one the
    /// next frame writes and binds, and fills it: the frame in flight `copy` (its fence
    /// waited) renders from it.
    pub fn use_frame_copy(&mut self, ctx: &Context, copy: usize) -> Result<()> {
        self.frame_copy = copy % FRAMES_IN_FLIGHT;
        self.write_frame_data();
        self.write_lights(ctx)
    }

    /// Moves the camera without uploading anything else (the GPU must not be using the
    /// current copy of the frame data: see [`SceneGpu::use_frame_copy`]).
    pub fn set_camera(&mut self, view_proj: Mat4, camera_position: Vec3) {
        self.frame_data.view_proj = view_proj.to_cols_array_2d();
        self.frame_data.inv_view_proj = view_proj.inverse().to_cols_array_2d();
        self.frame_data.camera_pos = camera_position.extend(1.0).to_array();
        self.frame_data.jitter = [0.0; 4];
        self.accumulated_frame = 0;
        self.write_frame_data();
    }

    /// Records that the next frame is frame `k` of an accumulated mean, its `view_proj` moved
    /// by `ndc` (normalised device coordinates, [`crate::accumulate::jitter_ndc`]); the
    /// lights and the camera reset it to frame 0, unmoved.
    pub fn set_jitter(&mut self, k: u32, ndc: Vec2) {
        self.accumulated_frame = k;
        self.frame_data.jitter = [ndc.x, ndc.y, k as f32, 0.0];
        self.write_frame_data();
    }

    /// Which frame of an accumulated mean the next frame is (0: the first, or none).
    pub fn accumulated_frame(&self) -> u32 {
        self.accumulated_frame
    }

    /// What shadow map `map` serves (`None` past the last one).
    pub fn shadow_map_summary(&self, map: u32) -> Option<ShadowMapSummary> {
        let resolution = self.frame_data.shadow[1] as u32;
        summarize(&self.lights, &self.shadow_maps, map, resolution)
    }

    /// The side of the corner of its layer that each of shadow maps `maps` renders into, as a
    /// share of the layer's side (`GpuShadowMap::params[3]`; the whole layer for an index past
    /// the scene's maps, so that a layer is never left uncleared).
    pub fn shadow_map_shares(&self, maps: Range<u32>) -> Vec<f32> {
        let share = |map: u32| {
            self.shadow_maps
                .get(map as usize)
                .map_or(1.0, |m| m.params[3])
        };
        maps.map(share).collect()
    }

    /// The lights in batches of at most `max_lights`; with `culled` lookups cut also where a
    /// batch would need more shadow maps than a tile mask has bits
    /// (`passes::light_tiles::MAX_MAPS`).
    pub fn batches(&self, max_lights: u32, culled: bool) -> Vec<Range<u32>> {
        let max_maps = if culled {
            crate::passes::light_tiles::MAX_MAPS
        } else {
            u32::MAX
        };
        split_batches(&self.map_of_light, self.light_count, max_lights, max_maps)
    }

    /// The irradiance lights `lights` (a batch) give an upward-facing surface, unshadowed: the
    /// light batch's sum for a level Lambertian surface or a shadow catcher.
    pub fn upward_irradiance(&self, lights: Range<u32>) -> [f32; 4] {
        upward_irradiance(&self.lights[lights.start as usize..lights.end as usize])
    }

    /// The shadow maps that lights `lights` (a batch) are shadowed by: consecutive, as the
    /// lights are sorted by map.
    pub fn maps_of(&self, lights: Range<u32>) -> Range<u32> {
        let map = |i: u32| self.map_of_light.get(i as usize).copied().unwrap_or(0);
        if lights.is_empty() {
            return 0..0;
        }
        map(lights.start)..map(lights.end - 1) + 1
    }

    /// The draws of the G-buffer for an image `height` samples high: with `level_of_detail`
    /// each mesh's coarsest copy whose error stays under a share of a sample at the current
    /// camera (`crate::scene::lod`), else every mesh itself; with `back_face_culling` the back
    /// faces of a copy that is a solid seen from outside culled (`crate::scene::solid`).
    pub fn gbuffer_draws(
        &self,
        height: u32,
        level_of_detail: bool,
        back_face_culling: bool,
    ) -> Vec<MeshDraw> {
        let view_proj = Mat4::from_cols_array_2d(&self.frame_data.view_proj);
        self.draws
            .iter()
            .zip(&self.draw_levels)
            .map(|(draw, (bounds, levels))| {
                let scale = level_of_detail
                    .then(|| mesh_lod::pixels_per_metre(&view_proj, bounds, height))
                    .flatten();
                let level = mesh_lod::choose(levels, scale);
                MeshDraw {
                    first_index: level.first_index,
                    index_count: level.index_count,
                    cull_back_faces: back_face_culling
                        && level.solid
                        && seen_from_outside(&view_proj, bounds),
                    ..*draw
                }
            })
            .collect()
    }

    /// The draws of the shadow maps: with `back_face_culling` the back faces of solid casters
    /// culled (the maps' projections reach past every caster, so they see each from outside).
    pub fn shadow_draws(&self, back_face_culling: bool) -> Vec<MeshDraw> {
        self.draws
            .iter()
            .map(|draw| MeshDraw {
                cull_shadow_back_faces: back_face_culling && draw.cull_shadow_back_faces,
                ..*draw
            })
            .collect()
    }

    pub fn bindings(&self, renderer: &Renderer) -> FrameBindings {
        FrameBindings {
            frame: self.frames[self.frame_copy].buffer,
            lights: self.light_copies[self.frame_copy].lights.view,
            light_count: self.light_count,
            shadow_maps: self.light_copies[self.frame_copy].shadow_maps.view,
            caster_cells_first: self.shadow_maps.len() as u32 * SHADOW_MAP_TEXELS,
            shadow_bias: self.shadow_bias,
            reflection_shadows: self.reflection_shadows,
            environment: self.environment.view,
            reflected_environment: self.reflected_environment.view,
            samplers: renderer.samplers,
            fallback_shadow_map: renderer.fallback_shadow_map.view,
            fallback_tile_masks: renderer.fallback_tile_masks.view,
        }
    }

    pub fn destroy(&mut self, ctx: &Context) {
        for b in &mut self.buffers {
            b.destroy(ctx);
        }
        for t in &mut self.textures {
            t.destroy(ctx);
        }
        for s in self.samplers.drain(..) {
            unsafe { ctx.device.destroy_sampler(s, None) };
        }
        self.environment.destroy(ctx);
        self.reflected_environment.destroy(ctx);
        for frame in &mut self.frames {
            frame.destroy(ctx);
        }
        for copy in &mut self.light_copies {
            copy.lights.destroy(ctx);
            copy.shadow_maps.destroy(ctx);
        }
    }
}

/// Bilinear sampling with the glTF texture's wrap modes.
fn texture_sampler(ctx: &Context, texture: &Texture) -> Result<vk::Sampler> {
    let mode = |wrap: WrapMode| match wrap {
        WrapMode::Repeat => vk::SamplerAddressMode::REPEAT,
        WrapMode::MirroredRepeat => vk::SamplerAddressMode::MIRRORED_REPEAT,
        WrapMode::ClampToEdge => vk::SamplerAddressMode::CLAMP_TO_EDGE,
    };
    let info = vk::SamplerCreateInfo::default()
        .mag_filter(vk::Filter::LINEAR)
        .min_filter(vk::Filter::LINEAR)
        .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
        .address_mode_u(mode(texture.wrap_u))
        .address_mode_v(mode(texture.wrap_v))
        .max_lod(0.0);
    Ok(unsafe { ctx.device.create_sampler(&info, None)? })
}

fn interleave(mesh: &Mesh) -> Vec<[f32; 11]> {
    (0..mesh.positions.len())
        .map(|i| {
            let p = mesh.positions[i];
            let n = mesh.normals.get(i).copied().unwrap_or([0.0, 1.0, 0.0]);
            let t = mesh.texcoords.get(i).copied().unwrap_or([0.0, 0.0]);
            let c = mesh.colors.get(i).copied().unwrap_or([1.0; 3]);
            [
                p[0], p[1], p[2], n[0], n[1], n[2], t[0], t[1], c[0], c[1], c[2],
            ]
        })
        .collect()
}

/// A lat-long map with its mip levels (`levels[0]` the map itself, already rotated and scaled)
/// as an RGBA32F texture; alpha from `alpha` (one value per texel of each level), else 1.
fn upload_environment(
    ctx: &Context,
    name: &str,
    levels: &[EnvMap],
    alpha: Option<&[Vec<f32>]>,
) -> Result<Image> {
    let map = &levels[0];
    let levels: Vec<Vec<[f32; 4]>> = levels
        .iter()
        .enumerate()
        .map(|(k, level)| {
            let alpha = alpha.map(|a| &a[k]);
            level
                .texels
                .iter()
                .enumerate()
                .map(|(i, t)| [t[0], t[1], t[2], alpha.map_or(1.0, |a| a[i])])
                .collect()
        })
        .collect();
    let bytes: Vec<&[u8]> = levels.iter().map(|l| bytemuck::cast_slice(l)).collect();
    Image::with_mips(
        ctx,
        name,
        vk::Format::R32G32B32A32_SFLOAT,
        vk::Extent2D {
            width: map.width as u32,
            height: map.height as u32,
        },
        &bytes,
    )
}

/// Lights `0..light_count` (their maps `map_of_light`, sorted) in batches of at most
/// `max_lights` lights and `max_maps` maps.
fn split_batches(
    map_of_light: &[u32],
    light_count: u32,
    max_lights: u32,
    max_maps: u32,
) -> Vec<Range<u32>> {
    let mut batches = Vec::new();
    let mut first = 0;
    while first < light_count {
        let mut end = (first + max_lights.max(1)).min(light_count);
        if let Some(maps) = map_of_light.get(first as usize..end as usize) {
            let past_last_map = maps[0].saturating_add(max_maps);
            end = first + maps.partition_point(|&map| map < past_last_map) as u32;
        }
        batches.push(first..end);
        first = end;
    }
    batches
}

#[cfg(test)]
mod tests {
    use super::{split_batches, SHADOW_MAP_TEXELS};

    /// The shaders read the records with the length they are written with (`lights.glsl`).
    #[test]
    fn the_shaders_read_map_records_as_they_are_written() {
        let shader = include_str!("../../shaders/include/lights.glsl");
        let declared = crate::vk::shaders::declared_constant(shader, "SHADOW_MAP_TEXELS");
        assert_eq!(declared, Some(SHADOW_MAP_TEXELS));
    }

    #[test]
    fn batches_hold_at_most_so_many_lights_and_maps() {
        // Two lights per map, six maps.
        let maps: Vec<u32> = (0..12).map(|i| i / 2).collect();
        assert_eq!(split_batches(&maps, 12, 12, 128), vec![(0..12)]);
        assert_eq!(split_batches(&maps, 12, 12, u32::MAX), vec![(0..12)]);
        assert_eq!(split_batches(&maps, 12, 5, 128), [0..5, 5..10, 10..12]);
        assert_eq!(split_batches(&maps, 12, 12, 4), [0..8, 8..12]);
        // A batch that starts within a map's run counts that map too.
        assert_eq!(split_batches(&maps, 12, 3, 2), [0..3, 3..6, 6..9, 9..12]);
        assert_eq!(split_batches(&maps, 12, 5, 2), [0..4, 4..8, 8..12]);
        // Without maps (no shadows), by light count alone.
        assert_eq!(split_batches(&[], 7, 3, 2), [0..3, 3..6, 6..7]);
    }
}
