//! The passes of a probelight frame, one module each; its shaders carry the same name.
//!
//! Every pass has a `new` that builds its pipeline once, and an `add` that declares the pass in
//! a frame's render graph: which images it reads and writes, and a callback that records its
//! draws. The callbacks capture only plain Vulkan handles (`Copy`), so a compiled graph does not
//! borrow the renderer. The light batch, whose shader has 54 variants of which a frame uses a
//! few, builds each variant the first time a frame declares it, and so does the coverage
//! resolve, specialised to the frame's sample counts.

pub mod accumulate;
pub mod bound;
pub mod coverage;
pub mod debug_view;
pub mod environment;
pub mod gbuffer;
pub mod glow;
pub mod light_batch;
pub mod light_tiles;
pub mod present;
pub mod readback;
pub mod resolve;
pub mod shadow;
pub mod shadow_moments;
pub mod tonemap;
pub mod vignette;

use std::cell::RefCell;

use anyhow::Result;
use ash::vk;

use crate::vk::pipeline::{Pipeline, PipelineDesc};
use crate::vk::pipelines::Pipelines;
use crate::vk::Context;

/// What a pass builds its pipelines with: in its `new`, or (the light batch) while a frame
/// is declared. The pipelines sit behind a `RefCell` because a frame is declared with the
/// renderer borrowed shared.
pub struct PassSetup<'a> {
    pub ctx: &'a Context,
    pub pipelines: &'a RefCell<Pipelines>,
    pub samplers: &'a Samplers,
    /// The HDR target's format.
    pub hdr_format: vk::Format,
}

impl PassSetup<'_> {
    /// The pipeline of `desc`, built on first use (the renderer owns and destroys it).
    pub fn pipeline(&self, desc: &PipelineDesc) -> Result<Pipeline> {
        self.pipelines.borrow_mut().get(self.ctx, desc)
    }
}

/// Every pass of the frame, with its pipelines: a new pass is a field here and a line in
/// [`Passes::new`], its module above, its shader, and its `add` in `frame::declare_shaded`.
pub struct Passes {
    pub shadow: shadow::ShadowPass,
    pub shadow_moments: shadow_moments::ShadowMomentsPass,
    pub accumulate: accumulate::AccumulatePass,
    pub gbuffer: gbuffer::GBufferPass,
    pub environment: environment::EnvironmentPass,
    pub light_tiles: light_tiles::LightTilesPass,
    pub light_batch: light_batch::LightBatchPass,
    pub resolve: resolve::ResolvePass,
    pub coverage: coverage::CoveragePass,
    pub glow: glow::GlowPass,
    pub vignette: vignette::VignettePass,
    pub tonemap: tonemap::TonemapPass,
    pub debug_view: debug_view::DebugViewPass,
}

impl Passes {
    pub fn new(setup: &PassSetup) -> Result<Passes> {
        Ok(Passes {
            shadow: shadow::ShadowPass::new(setup)?,
            shadow_moments: shadow_moments::ShadowMomentsPass::new(setup)?,
            accumulate: accumulate::AccumulatePass::new(setup)?,
            gbuffer: gbuffer::GBufferPass::new(setup)?,
            environment: environment::EnvironmentPass::new(setup)?,
            light_tiles: light_tiles::LightTilesPass::new(setup)?,
            light_batch: light_batch::LightBatchPass::new(setup)?,
            resolve: resolve::ResolvePass::new(setup)?,
            coverage: coverage::CoveragePass::new(setup)?,
            glow: glow::GlowPass::new(setup)?,
            vignette: vignette::VignettePass::new(setup)?,
            tonemap: tonemap::TonemapPass::new(setup)?,
            debug_view: debug_view::DebugViewPass::new(setup)?,
        })
    }
}

/// Formats of the frame's images.
pub mod formats {
    use ash::vk;
    pub const DEPTH: vk::Format = vk::Format::D32_SFLOAT;
    pub const SHADOW: vk::Format = vk::Format::D16_UNORM;
    /// Pre-filtered shadow maps' moments (d, d^2): 16 bits do not hold d^2 finely enough to
    /// tell a blocker from its receiver.
    pub const MOMENTS: vk::Format = vk::Format::R32G32_SFLOAT;
    pub const ALBEDO_METALLIC: vk::Format = vk::Format::R8G8B8A8_UNORM;
    pub const NORMAL_ROUGHNESS: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
    pub const REFLECTION: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
    /// The lean layout's octahedral facet normal (the plane of the triangle under a sample).
    pub const FACET_NORMAL: vk::Format = vk::Format::R16G16_SFLOAT;
    /// Every target of the paper's G-buffer layout.
    pub const PAPER: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
    pub const LDR: vk::Format = vk::Format::R8G8B8A8_SRGB;
}

/// One mesh ready to draw: interleaved vertices (position, normal, texcoord), u32 indices.
#[derive(Clone, Copy, Debug)]
pub struct MeshDraw {
    pub vertices: vk::Buffer,
    pub indices: vk::Buffer,
    /// The triangles the G-buffer draws: the mesh, or one of its simplified copies after it
    /// in `indices` (`crate::scene::lod`).
    pub first_index: u32,
    pub index_count: u32,
    /// What the shadow maps draw (`crate::shadows::lod`): packed positions, u32 indices.
    pub shadow_vertices: vk::Buffer,
    pub shadow_indices: vk::Buffer,
    pub shadow_index_count: u32,
    pub material: MaterialConstants,
    pub texture: vk::ImageView,
    pub texture_sampler: vk::Sampler,
    pub casts_shadow: bool,
    /// Whether the G-buffer culls this draw's back faces: its copy is a solid seen from
    /// outside (`crate::scene::solid`), which changes no pixel.
    pub cull_back_faces: bool,
    /// Whether the shadow maps cull the back faces of `shadow_vertices`. In `SceneGpu::draws`
    /// whether the casters are a solid (the maps see every caster from outside); in a
    /// frame's copies (`SceneGpu::shadow_draws`) whether that frame culls them.
    pub cull_shadow_back_faces: bool,
    /// Whether the surface takes part of its specular lobe from the environment reflection
    /// under the scene's lights and reflection switch (`SceneGpu` sets it); the G-buffer
    /// draws it with the variant that computes the reflection (`REFLECTS` in `gbuffer.frag`).
    pub reflects_environment: bool,
}

/// The widest side an image the passes render into may have on the device: the least of its
/// image and framebuffer limits (on lavapipe all 16384).
pub fn largest_attachment_side(limits: &vk::PhysicalDeviceLimits) -> u32 {
    limits
        .max_image_dimension2_d
        .min(limits.max_framebuffer_width)
        .min(limits.max_framebuffer_height)
}

/// The cull mode of a mesh draw: back faces culled for a solid seen from outside
/// ([`MeshDraw::cull_back_faces`]), else both sides drawn.
pub fn cull_mode(cull_back_faces: bool) -> vk::CullModeFlags {
    if cull_back_faces {
        vk::CullModeFlags::BACK
    } else {
        vk::CullModeFlags::NONE
    }
}

/// Records the draw of `mesh`'s G-buffer copy (its cull mode, vertex and index buffers), in a
/// pass whose pipeline and descriptors are bound: the G-buffer's and the coverage's.
pub fn draw_gbuffer_copy(rec: &crate::vk::RecordCtx, mesh: &MeshDraw) {
    let (device, cmd) = (&rec.device, rec.cmd);
    unsafe {
        device.cmd_set_cull_mode(cmd, cull_mode(mesh.cull_back_faces));
        device.cmd_bind_vertex_buffers(cmd, 0, &[mesh.vertices], &[0]);
        device.cmd_bind_index_buffer(cmd, mesh.indices, 0, vk::IndexType::UINT32);
        device.cmd_draw_indexed(cmd, mesh.index_count, 1, mesh.first_index, 0, 0);
    }
}

/// Push constants of the G-buffer fragment shader (`gbuffer.frag`, `Material`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MaterialConstants {
    pub base_color: [f32; 4],
    pub roughness: f32,
    pub metallic: f32,
    /// Scale of the dielectric specular layer; `SHADOW_CATCHER` marks the catcher ground.
    pub specular: f32,
    pub has_texture: f32,
}

/// `MaterialConstants::specular` of a shadow-catcher ground (`shaders/gbuffer.frag`).
pub const SHADOW_CATCHER: f32 = -1.0;

/// The frame's constant inputs that live outside the render graph (uploaded before it runs).
#[derive(Clone, Copy, Debug)]
pub struct FrameBindings {
    /// `FrameData` uniform buffer (`shaders/include/frame.glsl`).
    pub frame: vk::Buffer,
    /// `GpuLight` records, read as a texel buffer (`shaders/include/lights.glsl`).
    pub lights: vk::BufferView,
    pub light_count: u32,
    /// `GpuShadowMap` records, one per shadow map, read as a texel buffer; after them, from
    /// texel `caster_cells_first` on, each map's grid of its casters' nearest depths
    /// (`crate::shadows::cells`, four cells a texel).
    pub shadow_maps: vk::BufferView,
    pub caster_cells_first: u32,
    /// Scale of the shadow maps' depth bias and normal offset (`render.shadow_bias`).
    pub shadow_bias: f32,
    /// Whether a surface of the scene takes part of its specular lobe from the environment
    /// reflection, which the light batches then shadow (`REFLECTION_SHADOWS` in
    /// `light_batch.frag`).
    pub reflection_shadows: bool,
    /// The map as the background shows it (one mip level).
    pub environment: vk::ImageView,
    /// The map as glossy surfaces reflect it: a mip chain, black where a ground plane hides
    /// it (under the horizon, except the band the objects see past the ground's edge).
    pub reflected_environment: vk::ImageView,
    pub samplers: Samplers,
    /// Constant images bound where a pass's shader declares an input the frame does not have
    /// (never sampled then, but the descriptor must be valid): a one-layer shadow map (shadows
    /// off) and tile masks (no culling).
    pub fallback_shadow_map: vk::ImageView,
    pub fallback_tile_masks: vk::ImageView,
}

#[derive(Clone, Copy, Debug)]
pub struct Samplers {
    /// Trilinear, repeat in u and clamp in v: lat-long environment lookups.
    pub linear: vk::Sampler,
    /// Point sampling, clamped: G-buffer reads.
    pub nearest: vk::Sampler,
    /// Depth comparison (LESS_OR_EQUAL), point sampled: shadow-map taps.
    pub shadow: vk::Sampler,
    /// Bilinear, clamped, no mip levels: the glow's upsampling.
    pub linear_clamp: vk::Sampler,
    /// Pre-filtered shadow maps' moments: bilinear where the device filters RG32F, else point.
    pub moments: vk::Sampler,
}

impl Samplers {
    pub fn destroy(&self, ctx: &crate::vk::Context) {
        for sampler in [
            self.linear,
            self.nearest,
            self.shadow,
            self.linear_clamp,
            self.moments,
        ] {
            unsafe { ctx.device.destroy_sampler(sampler, None) };
        }
    }
}

/// `FrameData` of `shaders/include/frame.glsl` (std140).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameData {
    pub view_proj: [[f32; 4]; 4],
    pub inv_view_proj: [[f32; 4]; 4],
    pub camera_pos: [f32; 4],
    /// x = ground height, y = 1 when the ground is enabled.
    pub ground: [f32; 4],
    /// x = PCF radius in texels (yzw unused, for std140 alignment).
    pub shadow_filter: [u32; 4],
    /// x = normal offset in shadow texels, y = shadow-map resolution.
    pub shadow: [f32; 4],
    /// rgb: the unshadowed irradiance of an upward-facing surface (`sum E_i max(0, l_i.y)`),
    /// the denominator of the shadow catcher's shadowed/unshadowed ratio.
    pub catcher: [f32; 4],
    /// x = angular spacing of the lights in radians (`sqrt(solid angle / N)`), y = mip levels
    /// of the environment texture, z = its height in texels, w = 1 with the environment
    /// reflection on (0: the lights carry every specular lobe).
    pub reflection: [f32; 4],
    /// xy: the translation in normalised device coordinates that `view_proj` carries (an
    /// accumulated frame's sub-pixel jitter, `accumulate::jitter`), zw unused: the coverage
    /// pass takes it away again, to count over the pixels themselves.
    pub jitter: [f32; 4],
}

/// `GpuLight` of `shaders/include/lights.glsl` (std430).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuLight {
    /// xyz: unit vector toward the light; w: its spread (`env::Light::spread`), or
    /// -1 - spread if it is below the horizon of a ground.
    pub direction: [f32; 4],
    /// rgb: the light's `E_i`; w: the index of its shadow map.
    pub irradiance: [f32; 4],
}

/// `GpuShadowMap` of `shaders/include/lights.glsl` (std430): one map, shared by a cluster of
/// lights (`crate::shadows`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuShadowMap {
    /// The first three rows of the orthographic world -> clip projection; its last row is
    /// (0, 0, 0, 1) (`GpuShadowMap::view_proj`).
    pub view_proj_rows: [[f32; 4]; 3],
    /// xyz: the cluster's mean direction toward its lights; w: 0 (unused).
    pub direction: [f32; 4],
    /// x: texel size (m); y: tan of the cluster's RMS angular spread; z: metres from depth 0
    /// to 1; w: the share of its layer's side the map renders into.
    pub params: [f32; 4],
    /// x: the map's first light, y: its number of lights (the lights are sorted by map).
    pub lights: [u32; 4],
    /// rgb: what the map's lights give an upward-facing surface unshadowed,
    /// `sum E_i max(0, l_i.y)` (`upward_irradiance`); w: 0.
    pub upward_irradiance: [f32; 4],
}

impl GpuShadowMap {
    /// A record of the orthographic projection `view_proj` (a scene without bounds to fit
    /// gets a NaN one, which stays NaN).
    pub fn view_proj_rows(view_proj: &glam::Mat4) -> [[f32; 4]; 3] {
        debug_assert!(
            !view_proj.is_finite() || view_proj.row(3) == glam::Vec4::W,
            "not an orthographic projection: {view_proj}"
        );
        [0, 1, 2].map(|i| view_proj.row(i).to_array())
    }

    /// The world -> clip projection the record holds.
    pub fn view_proj(&self) -> glam::Mat4 {
        let [x, y, z] = self.view_proj_rows.map(glam::Vec4::from_array);
        glam::Mat4::from_cols(x, y, z, glam::Vec4::W).transpose()
    }
}
