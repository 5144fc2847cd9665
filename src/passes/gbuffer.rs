//! The G-buffer pass: draws every mesh once and stores what lighting needs per pixel, in one
//! of two layouts ([`GBufferLayout`]). Both keep a 32-bit depth buffer (the lighting passes
//! depth-test against it to skip background pixels) and the paper's fourth "environment"
//! target: the environment's reflection in glossy surfaces (RGBA16F), added once by the
//! environment pass. The lean layout also keeps each sample's facet normal, the plane of the
//! triangle under it (the light batch's self-shadowing of coarse meshes, `light_batch.frag`).

use anyhow::Result;
use ash::vk;
use probelight_graph::{ClearValue, ImageDesc, ImageExtent, ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::PassSetup;
use super::{draw_gbuffer_copy, formats, FrameBindings, MeshDraw};
use crate::vk::pipeline::{
    bind, push_constants, Blend, Descriptor, Pipeline, PipelineDesc, VertexInput,
};
use crate::vk::RecordCtx;

/// What the G-buffer stores.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GBufferLayout {
    /// The paper's outlook: depth instead of positions, an octahedral normal, 8 bits where
    /// they suffice. Base colour + metallic (RGBA8), normal + roughness + specular (RGBA16F),
    /// and the octahedral facet normal (RG16F).
    #[default]
    Lean,
    /// The paper's four RGBA16F targets: colour + reflectivity, normal + glossiness,
    /// environment, position (+ specular weight). No facet normal: the shading normal stands
    /// for it.
    Paper,
}

impl std::str::FromStr for GBufferLayout {
    type Err = String;

    /// `lean` or `paper`, in any case.
    fn from_str(name: &str) -> Result<Self, String> {
        match name.to_ascii_lowercase().as_str() {
            "lean" => Ok(GBufferLayout::Lean),
            "paper" => Ok(GBufferLayout::Paper),
            _ => Err(format!("expected lean or paper, got '{name}'")),
        }
    }
}

impl GBufferLayout {
    /// The command line's name: `lean` or `paper`.
    pub fn name(self) -> &'static str {
        match self {
            GBufferLayout::Lean => "lean",
            GBufferLayout::Paper => "paper",
        }
    }

    /// Formats of the colour targets, in shader output order (`gbuffer.frag`).
    fn color_formats(self) -> &'static [vk::Format] {
        match self {
            GBufferLayout::Lean => &[
                formats::ALBEDO_METALLIC,
                formats::NORMAL_ROUGHNESS,
                formats::REFLECTION,
                formats::FACET_NORMAL,
            ],
            GBufferLayout::Paper => &[formats::PAPER; 4],
        }
    }
}

/// The G-buffer images a pass wrote.
pub struct GBuffer {
    pub layout: GBufferLayout,
    pub depth: ImageHandle,
    /// Base colour + metallic ("colour + reflectivity").
    pub albedo_metallic: ImageHandle,
    /// Lean: octahedral normal, roughness, specular. Paper: normal, glossiness.
    pub normal_roughness: ImageHandle,
    pub reflection: ImageHandle,
    /// Paper: world position and specular weight. Lean: the octahedral normal of the
    /// triangle under each sample (its facet normal).
    pub fourth: ImageHandle,
}

#[derive(Clone, Copy)]
/// One pipeline per layout, with and without the environment reflection's code.
pub struct GBufferPass {
    /// By layout (lean, paper), then by `MeshDraw::reflects_environment` (no, yes).
    pipelines: [[Pipeline; 2]; 2],
}

impl GBufferPass {
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let variant = |layout: GBufferLayout, reflects: bool| {
            let paper = layout == GBufferLayout::Paper;
            setup.pipeline(&PipelineDesc {
                name: match (layout, reflects) {
                    (GBufferLayout::Lean, false) => "gbuffer (lean)",
                    (GBufferLayout::Lean, true) => "gbuffer (lean, reflecting)",
                    (GBufferLayout::Paper, false) => "gbuffer (paper)",
                    (GBufferLayout::Paper, true) => "gbuffer (paper, reflecting)",
                },
                vertex_shader: "gbuffer.vert",
                fragment_shader: Some("gbuffer.frag"),
                push_constant_bytes: std::mem::size_of::<super::MaterialConstants>() as u32,
                vertex_input: VertexInput::Mesh,
                color_formats: layout.color_formats(),
                depth_format: Some(formats::DEPTH),
                depth_compare: Some(vk::CompareOp::LESS),
                depth_write: true,
                blend: Blend::Replace,
                dynamic_depth_bias: false,
                dynamic_cull_mode: true,
                front_face: vk::FrontFace::COUNTER_CLOCKWISE,
                specialization: &[(1, paper as u32), (2, reflects as u32)],
            })
        };
        let layout =
            |layout| Ok::<_, anyhow::Error>([variant(layout, false)?, variant(layout, true)?]);
        Ok(GBufferPass {
            pipelines: [layout(GBufferLayout::Lean)?, layout(GBufferLayout::Paper)?],
        })
    }

    /// Declares the G-buffer pass at `scale` times the output size (the SSAA factor).
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        meshes: &[MeshDraw],
        scale: f32,
        layout: GBufferLayout,
    ) -> GBuffer {
        let image = |graph: &mut RenderGraph<RecordCtx>, name: &str, format| {
            graph.create_image(
                name,
                ImageDesc {
                    format,
                    extent: ImageExtent::OutputRelative { scale },
                    layers: 1,
                    mip_levels: 1,
                },
            )
        };
        let color_formats = layout.color_formats();
        let depth = image(graph, "depth", formats::DEPTH);
        let albedo = image(graph, "albedo_metallic", color_formats[0]);
        let normal = image(graph, "normal_roughness", color_formats[1]);
        let reflection = image(graph, "reflection", color_formats[2]);
        let fourth_name = match layout {
            GBufferLayout::Paper => "position",
            GBufferLayout::Lean => "facet_normal",
        };
        let fourth = image(graph, fourth_name, color_formats[3]);

        let mut pass = BoundPass::graphics(graph, "gbuffer");
        pass.uniform(bindings.frame);
        let texture = pass.texture_per_draw();
        pass.texture(bindings.reflected_environment, bindings.samplers.linear);
        let clear = LoadOp::Clear(ClearValue::Color([0.0; 4]));
        let albedo_metallic = pass.color(albedo, clear);
        let normal_roughness = pass.color(normal, clear);
        let reflection = pass.color(reflection, clear);
        let fourth = pass.color(fourth, clear);
        let depth = pass.depth(depth, LoadOp::Clear(ClearValue::Depth(1.0)));
        let pipelines = self.pipelines[(layout == GBufferLayout::Paper) as usize];
        let meshes = meshes.to_vec();
        pass.record(move |rec, descriptors| {
            rec.set_full_viewport();
            let mut descriptors = descriptors.to_vec();
            for mesh in &meshes {
                let pipeline = pipelines[mesh.reflects_environment as usize];
                descriptors[texture] = Descriptor::Sampled(mesh.texture, mesh.texture_sampler);
                bind(
                    &rec.device,
                    &rec.push_descriptor,
                    rec.cmd,
                    &pipeline,
                    &descriptors,
                );
                push_constants(&rec.device, rec.cmd, &pipeline, &mesh.material);
                draw_gbuffer_copy(rec, mesh);
            }
        });
        GBuffer {
            layout,
            depth,
            albedo_metallic,
            normal_roughness,
            reflection,
            fourth,
        }
    }
}
