//! Graphics pipelines for dynamic rendering, each with one push-descriptor set: a pass records
//! its descriptors at record time, when the render graph's images exist.
//!
//! [`Pipelines`](super::pipelines::Pipelines) owns every pipeline: a pass asks it for the
//! pipeline of a [`PipelineDesc`] and keeps the returned handle; the same description gives
//! the same pipeline, and the owner alone destroys them, so no pass has a `destroy()` and a
//! failed build leaks nothing.

use anyhow::Result;
use ash::vk;

pub use super::binding::{bind, draw_fullscreen, push_constants, Descriptor};

use super::binding::BindingLayout;
use super::context::Context;
use super::reflect;
use super::shaders::create_module;

/// Vertex input of a pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VertexInput {
    /// No vertex buffer (fullscreen triangle from `gl_VertexIndex`).
    None,
    /// Interleaved position, normal, texcoord, colour (44-byte stride) at locations 0-3.
    Mesh,
    /// Positions alone, tightly packed (12-byte stride), at location 0: shadow casters.
    Positions,
    /// The position alone of the interleaved mesh vertex (44-byte stride), at location 0: the
    /// coverage pass, which draws the G-buffer's vertex buffers.
    MeshPositions,
}

/// Byte stride of the interleaved mesh vertex: position (3), normal (3), texcoord (2) and
/// colour (3) floats.
pub const MESH_VERTEX_STRIDE: u32 = 44;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Blend {
    Replace,
    /// `dst += src`: the light-batch passes add their lights into the HDR target.
    Additive,
    /// `dst = w src + (1 - w) dst` with `w` the blend constants' alpha, set per draw
    /// (`cmd_set_blend_constants`): a running mean.
    RunningMean,
}

#[derive(Debug)]
pub struct PipelineDesc<'a> {
    pub name: &'a str,
    pub vertex_shader: &'a str,
    pub fragment_shader: Option<&'a str>,
    pub push_constant_bytes: u32,
    pub vertex_input: VertexInput,
    pub color_formats: &'a [vk::Format],
    pub depth_format: Option<vk::Format>,
    pub depth_compare: Option<vk::CompareOp>,
    pub depth_write: bool,
    pub blend: Blend,
    /// Slope-scaled raster depth bias on, its factors set while recording
    /// (`cmd_set_depth_bias`): shadow maps, whose bias a scene scales.
    pub dynamic_depth_bias: bool,
    /// Cull mode set per draw (`cmd_set_cull_mode`; none until set): mesh passes, which cull
    /// the back faces of solids (`crate::scene::solid`).
    pub dynamic_cull_mode: bool,
    /// The winding of a front face in framebuffer space (+y down). Meshes wind front faces
    /// counter-clockwise seen from outside; a projection that flips y (the camera's) keeps
    /// that winding on screen, one that does not (the shadow maps') reverses it.
    pub front_face: vk::FrontFace,
    /// Specialization constants (bool constants as 0 or 1), by constant_id.
    pub specialization: &'a [(u32, u32)],
}

impl<'a> PipelineDesc<'a> {
    /// A fullscreen pass: the one triangle of `fullscreen.vert`, `fragment_shader` drawing
    /// into `color_formats`, no depth, no blending, no push constants, no specialization.
    /// Passes change what differs with struct update syntax (`..PipelineDesc::fullscreen(..)`).
    pub fn fullscreen(
        name: &'a str,
        fragment_shader: &'a str,
        color_formats: &'a [vk::Format],
    ) -> Self {
        PipelineDesc {
            name,
            vertex_shader: "fullscreen.vert",
            fragment_shader: Some(fragment_shader),
            push_constant_bytes: 0,
            vertex_input: VertexInput::None,
            color_formats,
            depth_format: None,
            depth_compare: None,
            depth_write: false,
            blend: Blend::Replace,
            dynamic_depth_bias: false,
            dynamic_cull_mode: false,
            front_face: vk::FrontFace::COUNTER_CLOCKWISE,
            specialization: &[],
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct Pipeline {
    pub pipeline: vk::Pipeline,
    pub layout: vk::PipelineLayout,
    pub set_layout: vk::DescriptorSetLayout,
    /// What its shaders declare at bindings 0, 1, ...: what [`bind`] must be given.
    pub bindings: BindingLayout,
}

/// The SPIR-V of `desc`'s stages.
#[derive(Clone, PartialEq)]
pub(super) struct Stages {
    pub vertex: Vec<u32>,
    pub fragment: Option<Vec<u32>>,
}

impl Stages {
    /// The descriptor set layout the stages declare (`vk::reflect`): binding i's type and the
    /// stages that use it.
    fn layout(
        &self,
        desc: &PipelineDesc,
    ) -> Result<Vec<(vk::DescriptorType, vk::ShaderStageFlags)>> {
        let mut stages = vec![(
            vk::ShaderStageFlags::VERTEX,
            reflect::descriptor_bindings(desc.vertex_shader, &self.vertex)
                .map_err(anyhow::Error::msg)?,
        )];
        if let (Some(name), Some(words)) = (desc.fragment_shader, &self.fragment) {
            stages.push((
                vk::ShaderStageFlags::FRAGMENT,
                reflect::descriptor_bindings(name, words).map_err(anyhow::Error::msg)?,
            ));
        }
        reflect::merge_stages(desc.name, &stages).map_err(anyhow::Error::msg)
    }

    /// An error unless these stages (compiled from a shader folder) declare the bindings that
    /// the built-in shaders of `desc` declare: a pass binds what its built-in shaders read, and
    /// an edit that stops reading a binding (the compiler then leaves it out) or reads another
    /// type there would not fit the pass.
    pub(super) fn check_bindings_as_built_in(
        &self,
        desc: &PipelineDesc,
        dir: &std::path::Path,
    ) -> Result<()> {
        let built_in = |name: &str| {
            super::shaders::builtin_spirv(name)
                .map(<[u32]>::to_vec)
                .ok_or_else(|| anyhow::anyhow!("no built-in shader named {name}"))
        };
        let expected = Stages {
            vertex: built_in(desc.vertex_shader)?,
            fragment: desc.fragment_shader.map(built_in).transpose()?,
        }
        .layout(desc)?;
        let found = self.layout(desc)?;
        let types = |layout: &[(vk::DescriptorType, vk::ShaderStageFlags)], i: usize| {
            layout.get(i).map(|(ty, _)| *ty)
        };
        let differs =
            (0..expected.len().max(found.len())).find(|&i| types(&expected, i) != types(&found, i));
        if let Some(i) = differs {
            let files = match desc.fragment_shader {
                Some(fragment) => {
                    format!(
                        "{} (with {})",
                        dir.join(fragment).display(),
                        desc.vertex_shader
                    )
                }
                None => dir.join(desc.vertex_shader).display().to_string(),
            };
            let describe = |ty: Option<vk::DescriptorType>| match ty {
                Some(ty) => format!("{ty:?}"),
                None => "nothing (no code reads it)".to_owned(),
            };
            anyhow::bail!(
                "{files}: binding {i} declares {} where the built-in shaders declare {}, which \
                 is what the pass binds (keep every binding read, and its type)",
                describe(types(&found, i)),
                describe(types(&expected, i))
            );
        }
        Ok(())
    }
}

/// Builds the pipeline of `desc`, its layout reflected from its shaders; on failure, destroys
/// what it had created.
pub(super) fn build(ctx: &Context, desc: &PipelineDesc, stages: &Stages) -> Result<Pipeline> {
    let layout_bindings = stages.layout(desc)?;
    let types: Vec<_> = layout_bindings.iter().map(|(ty, _)| *ty).collect();
    // Checked before any Vulkan object exists, so its error leaks nothing.
    let binding_layout = BindingLayout::new(desc.name, &types)?;
    let bindings: Vec<_> = layout_bindings
        .iter()
        .enumerate()
        .map(|(i, (ty, stages))| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(i as u32)
                .descriptor_type(*ty)
                .descriptor_count(1)
                .stage_flags(*stages)
        })
        .collect();
    let set_layout = unsafe {
        ctx.device.create_descriptor_set_layout(
            &vk::DescriptorSetLayoutCreateInfo::default()
                .flags(vk::DescriptorSetLayoutCreateFlags::PUSH_DESCRIPTOR_KHR)
                .bindings(&bindings),
            None,
        )?
    };
    let push_ranges = [vk::PushConstantRange {
        stage_flags: vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
        offset: 0,
        size: desc.push_constant_bytes,
    }];
    let set_layouts = [set_layout];
    let mut layout_info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
    if desc.push_constant_bytes > 0 {
        layout_info = layout_info.push_constant_ranges(&push_ranges);
    }
    let layout = match unsafe { ctx.device.create_pipeline_layout(&layout_info, None) } {
        Ok(layout) => layout,
        Err(e) => {
            unsafe { ctx.device.destroy_descriptor_set_layout(set_layout, None) };
            return Err(e.into());
        }
    };
    let result = build_with_shaders(ctx, desc, stages, layout);
    match result {
        Ok(pipeline) => {
            ctx.set_name(pipeline, desc.name);
            Ok(Pipeline {
                pipeline,
                layout,
                set_layout,
                bindings: binding_layout,
            })
        }
        Err(e) => {
            unsafe {
                ctx.device.destroy_pipeline_layout(layout, None);
                ctx.device.destroy_descriptor_set_layout(set_layout, None);
            }
            Err(e)
        }
    }
}

/// Compiles `desc`'s shader modules, builds the pipeline, and destroys the modules.
fn build_with_shaders(
    ctx: &Context,
    desc: &PipelineDesc,
    stages: &Stages,
    layout: vk::PipelineLayout,
) -> Result<vk::Pipeline> {
    let vertex = create_module(ctx, desc.vertex_shader, &stages.vertex)?;
    let fragment = match desc
        .fragment_shader
        .zip(stages.fragment.as_deref())
        .map(|(name, words)| create_module(ctx, name, words))
    {
        Some(Ok(module)) => Some(module),
        Some(Err(e)) => {
            unsafe { ctx.device.destroy_shader_module(vertex, None) };
            return Err(e);
        }
        None => None,
    };
    let result = build_pipeline(ctx, desc, layout, vertex, fragment);
    unsafe {
        ctx.device.destroy_shader_module(vertex, None);
        if let Some(f) = fragment {
            ctx.device.destroy_shader_module(f, None);
        }
    }
    result
}

fn build_pipeline(
    ctx: &Context,
    desc: &PipelineDesc,
    layout: vk::PipelineLayout,
    vertex: vk::ShaderModule,
    fragment: Option<vk::ShaderModule>,
) -> Result<vk::Pipeline> {
    let spec_data: Vec<u32> = desc.specialization.iter().map(|(_, v)| *v).collect();
    let spec_entries: Vec<_> = desc
        .specialization
        .iter()
        .enumerate()
        .map(|(i, (id, _))| vk::SpecializationMapEntry {
            constant_id: *id,
            offset: (i * 4) as u32,
            size: 4,
        })
        .collect();
    let spec_bytes: &[u8] = bytemuck_u32(&spec_data);
    let spec_info = vk::SpecializationInfo::default()
        .map_entries(&spec_entries)
        .data(spec_bytes);
    let mut stages = vec![vk::PipelineShaderStageCreateInfo::default()
        .stage(vk::ShaderStageFlags::VERTEX)
        .module(vertex)
        .name(c"main")
        .specialization_info(&spec_info)];
    if let Some(f) = fragment {
        stages.push(
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(f)
                .name(c"main")
                .specialization_info(&spec_info),
        );
    }

    let vertex_bindings = [vk::VertexInputBindingDescription {
        binding: 0,
        stride: match desc.vertex_input {
            VertexInput::Positions => 12,
            _ => MESH_VERTEX_STRIDE,
        },
        input_rate: vk::VertexInputRate::VERTEX,
    }];
    let all_attributes = [
        vk::VertexInputAttributeDescription {
            location: 0,
            binding: 0,
            format: vk::Format::R32G32B32_SFLOAT,
            offset: 0,
        },
        vk::VertexInputAttributeDescription {
            location: 1,
            binding: 0,
            format: vk::Format::R32G32B32_SFLOAT,
            offset: 12,
        },
        vk::VertexInputAttributeDescription {
            location: 2,
            binding: 0,
            format: vk::Format::R32G32_SFLOAT,
            offset: 24,
        },
        vk::VertexInputAttributeDescription {
            location: 3,
            binding: 0,
            format: vk::Format::R32G32B32_SFLOAT,
            offset: 32,
        },
    ];
    let vertex_input = match desc.vertex_input {
        VertexInput::None => vk::PipelineVertexInputStateCreateInfo::default(),
        VertexInput::Mesh => vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(&vertex_bindings)
            .vertex_attribute_descriptions(&all_attributes),
        VertexInput::Positions | VertexInput::MeshPositions => {
            vk::PipelineVertexInputStateCreateInfo::default()
                .vertex_binding_descriptions(&vertex_bindings)
                .vertex_attribute_descriptions(&all_attributes[..1])
        }
    };
    let input_assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
        .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewport = vk::PipelineViewportStateCreateInfo::default()
        .viewport_count(1)
        .scissor_count(1);
    let mut raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(vk::CullModeFlags::NONE)
        .front_face(desc.front_face)
        .line_width(1.0);
    if desc.dynamic_depth_bias {
        raster = raster.depth_bias_enable(true);
    }
    let multisample = vk::PipelineMultisampleStateCreateInfo::default()
        .rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(desc.depth_compare.is_some())
        .depth_write_enable(desc.depth_write)
        .depth_compare_op(desc.depth_compare.unwrap_or(vk::CompareOp::ALWAYS));
    let blend_attachment = match desc.blend {
        Blend::Replace => vk::PipelineColorBlendAttachmentState::default()
            .color_write_mask(vk::ColorComponentFlags::RGBA),
        Blend::Additive => vk::PipelineColorBlendAttachmentState::default()
            .blend_enable(true)
            .src_color_blend_factor(vk::BlendFactor::ONE)
            .dst_color_blend_factor(vk::BlendFactor::ONE)
            .color_blend_op(vk::BlendOp::ADD)
            .src_alpha_blend_factor(vk::BlendFactor::ONE)
            .dst_alpha_blend_factor(vk::BlendFactor::ONE)
            .alpha_blend_op(vk::BlendOp::ADD)
            .color_write_mask(vk::ColorComponentFlags::RGBA),
        Blend::RunningMean => vk::PipelineColorBlendAttachmentState::default()
            .blend_enable(true)
            .src_color_blend_factor(vk::BlendFactor::CONSTANT_ALPHA)
            .dst_color_blend_factor(vk::BlendFactor::ONE_MINUS_CONSTANT_ALPHA)
            .color_blend_op(vk::BlendOp::ADD)
            .src_alpha_blend_factor(vk::BlendFactor::CONSTANT_ALPHA)
            .dst_alpha_blend_factor(vk::BlendFactor::ONE_MINUS_CONSTANT_ALPHA)
            .alpha_blend_op(vk::BlendOp::ADD)
            .color_write_mask(vk::ColorComponentFlags::RGBA),
    };
    let blend_attachments = vec![blend_attachment; desc.color_formats.len()];
    let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
    let mut dynamic_states = vec![vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    if desc.blend == Blend::RunningMean {
        dynamic_states.push(vk::DynamicState::BLEND_CONSTANTS);
    }
    if desc.dynamic_depth_bias {
        dynamic_states.push(vk::DynamicState::DEPTH_BIAS);
    }
    if desc.dynamic_cull_mode {
        dynamic_states.push(vk::DynamicState::CULL_MODE);
    }
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
    let mut rendering = vk::PipelineRenderingCreateInfo::default()
        .color_attachment_formats(desc.color_formats)
        .depth_attachment_format(desc.depth_format.unwrap_or(vk::Format::UNDEFINED));

    let info = vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&input_assembly)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(layout)
        .push_next(&mut rendering);
    let pipelines = unsafe {
        ctx.device
            .create_graphics_pipelines(vk::PipelineCache::null(), &[info], None)
            .map_err(|(_, e)| e)?
    };
    Ok(pipelines[0])
}

fn bytemuck_u32(words: &[u32]) -> &[u8] {
    // SAFETY: u32 has no padding and any byte pattern is a valid u8.
    unsafe { std::slice::from_raw_parts(words.as_ptr().cast(), std::mem::size_of_val(words)) }
}
