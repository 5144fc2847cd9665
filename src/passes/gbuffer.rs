//! The G-buffer pass: draws every mesh once and stores what lighting needs per pixel. The lean
//! layout (the paper's outlook: depth instead of positions, compact normals, 8 bits where they
//! suffice) is base colour + metallic (RGBA8), octahedral normal + roughness + specular
//! (RGBA16F) and a 32-bit depth buffer, plus the paper's "environment" target: the reflection
//! of the environment in glossy surfaces (RGBA16F), added once by the environment pass.

use anyhow::Result;
use ash::vk;
use probelight_graph::{ClearValue, ImageDesc, ImageExtent, ImageHandle, LoadOp, PassKind, RenderGraph};

use super::{formats, FrameBindings, MeshDraw};
use crate::vk::pipeline::{bind, push_constants, Blend, Descriptor, Pipeline, PipelineDesc, VertexInput};
use crate::vk::{Context, RecordCtx};

/// The G-buffer images a pass wrote.
pub struct GBuffer {
    pub depth: ImageHandle,
    pub albedo_metallic: ImageHandle,
    pub normal_roughness: ImageHandle,
    pub reflection: ImageHandle,
}

#[derive(Clone, Copy)]
pub struct GBufferPass {
    pipeline: Pipeline,
}

impl GBufferPass {
    pub fn new(ctx: &Context) -> Result<Self> {
        let pipeline = Pipeline::new(
            ctx,
            &PipelineDesc {
                name: "gbuffer",
                vertex_shader: "gbuffer.vert",
                fragment_shader: Some("gbuffer.frag"),
                bindings: &[
                    (
                        vk::DescriptorType::UNIFORM_BUFFER,
                        vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                    ),
                    (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT),
                    (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, vk::ShaderStageFlags::FRAGMENT),
                ],
                push_constant_bytes: std::mem::size_of::<super::MaterialConstants>() as u32,
                vertex_input: VertexInput::Mesh { positions_only: false },
                color_formats: &[formats::ALBEDO_METALLIC, formats::NORMAL_ROUGHNESS, formats::REFLECTION],
                depth_format: Some(formats::DEPTH),
                depth_compare: Some(vk::CompareOp::LESS),
                depth_write: true,
                blend: Blend::Replace,
                depth_bias: None,
                specialization: &[],
            },
        )?;
        Ok(GBufferPass { pipeline })
    }

    pub fn destroy(&self, ctx: &Context) {
        self.pipeline.destroy(ctx);
    }

    /// Declares the G-buffer pass at `scale` times the output size (the SSAA factor).
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        meshes: &[MeshDraw],
        scale: f32,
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
        let depth = image(graph, "depth", formats::DEPTH);
        let albedo = image(graph, "albedo_metallic", formats::ALBEDO_METALLIC);
        let normal = image(graph, "normal_roughness", formats::NORMAL_ROUGHNESS);
        let reflection = image(graph, "reflection", formats::REFLECTION);

        let mut pass = graph.add_pass("gbuffer", PassKind::Graphics);
        let clear = LoadOp::Clear(ClearValue::Color([0.0; 4]));
        let albedo_metallic = pass.write_color(albedo, clear.clone());
        let normal_roughness = pass.write_color(normal, clear.clone());
        let reflection = pass.write_color(reflection, clear);
        let depth = pass.write_depth(depth, LoadOp::Clear(ClearValue::Depth(1.0)));
        let pipeline = self.pipeline;
        let meshes = meshes.to_vec();
        let bindings = *bindings;
        pass.execute(move |rec: &mut RecordCtx| {
            rec.set_full_viewport();
            for mesh in &meshes {
                bind(
                    &rec.device,
                    &rec.push_descriptor,
                    rec.cmd,
                    &pipeline,
                    &[
                        Descriptor::Uniform(bindings.frame),
                        Descriptor::Sampled(mesh.texture, bindings.samplers.linear),
                        Descriptor::Sampled(bindings.environment, bindings.samplers.linear),
                    ],
                );
                push_constants(&rec.device, rec.cmd, &pipeline, &mesh.material);
                unsafe {
                    rec.device.cmd_bind_vertex_buffers(rec.cmd, 0, &[mesh.vertices], &[0]);
                    rec.device.cmd_bind_index_buffer(rec.cmd, mesh.indices, 0, vk::IndexType::UINT32);
                    rec.device.cmd_draw_indexed(rec.cmd, mesh.index_count, 1, 0, 0, 0);
                }
            }
        });
        GBuffer {
            depth,
            albedo_metallic,
            normal_roughness,
            reflection,
        }
    }
}
