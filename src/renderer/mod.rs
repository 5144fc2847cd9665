//! The renderer: the Vulkan context, every pass's pipeline, and the scene's data on the GPU.
//! `render` turns a scene and options into an image by building a frame graph (`frame/`),
//! compiling it, and executing the plan.

use std::cell::RefCell;
use std::path::Path;

use anyhow::Result;
use ash::vk;

use crate::passes::{formats, PassSetup, Passes, Samplers};
use crate::vk::pipelines::Pipelines;
use crate::vk::{Context, ContextOptions, Image};

mod gpu_lights;
mod scene_gpu;

pub use gpu_lights::ShadowMapSummary;
pub use scene_gpu::{SceneGpu, SceneInputs};

/// The HDR target's format. 16-bit float as in the paper; shading clamps to its finite range.
pub const DEFAULT_HDR_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;

pub struct Renderer {
    pub passes: Passes,
    /// Owns every pass's pipelines (the passes keep handles); the light batch adds its
    /// variants while frames are declared ([`Renderer::pass_setup`]).
    pipelines: RefCell<Pipelines>,
    pub samplers: Samplers,
    /// A 1x1 white texture for meshes without a base-colour texture.
    white_texture: Image,
    /// A one-layer shadow map that is bound, never sampled, when shadows are off.
    pub fallback_shadow_map: Image,
    /// Tile masks (`passes::light_tiles`) bound, never read, when shadows are off.
    pub fallback_tile_masks: Image,
    pub hdr_format: vk::Format,
    // Declared last: dropped after everything above was destroyed with it.
    pub ctx: Context,
}

impl Renderer {
    /// The device, every pipeline, the samplers and the fallback images. A failure part-way
    /// destroys what was made.
    pub fn new(options: &ContextOptions, hdr_format: vk::Format) -> Result<Self> {
        let ctx = Context::new(options)?;
        let samplers = create_samplers(&ctx)?;
        let pipelines = RefCell::new(Pipelines::default());
        let setup = PassSetup {
            ctx: &ctx,
            pipelines: &pipelines,
            samplers: &samplers,
            hdr_format,
        };
        let passes = match Passes::new(&setup) {
            Ok(passes) => passes,
            Err(e) => {
                pipelines.borrow_mut().destroy(&ctx);
                samplers.destroy(&ctx);
                return Err(e);
            }
        };
        let mut images = Vec::new();
        let made = (|| -> Result<()> {
            let one = vk::Extent2D {
                width: 1,
                height: 1,
            };
            let white = vk::Format::R8G8B8A8_UNORM;
            images.push(Image::with_data(&ctx, "white", white, one, &[255; 4])?);
            images.push(cleared_depth_array(&ctx)?);
            let masks = crate::passes::light_tiles::MASK_FORMAT;
            images.push(Image::with_data(
                &ctx,
                "no tile masks",
                masks,
                one,
                &[0; 16],
            )?);
            Ok(())
        })();
        if let Err(e) = made {
            for mut image in images {
                image.destroy(&ctx);
            }
            pipelines.borrow_mut().destroy(&ctx);
            samplers.destroy(&ctx);
            return Err(e);
        }
        let [white_texture, fallback_shadow_map, fallback_tile_masks]: [Image; 3] = images
            .try_into()
            .unwrap_or_else(|_| unreachable!("three images made"));
        log::debug!("{} pipelines built", pipelines.borrow().len());
        Ok(Renderer {
            passes,
            pipelines,
            samplers,
            white_texture,
            fallback_shadow_map,
            fallback_tile_masks,
            hdr_format,
            ctx,
        })
    }

    pub fn white_texture(&self) -> vk::ImageView {
        self.white_texture.view
    }

    /// What a frame's declaration builds the pipelines it asks for with.
    pub fn pass_setup(&self) -> PassSetup<'_> {
        PassSetup {
            ctx: &self.ctx,
            pipelines: &self.pipelines,
            samplers: &self.samplers,
            hdr_format: self.hdr_format,
        }
    }

    /// Rebuilds the passes' pipelines from the shaders in `dir` (the window's shader reload):
    /// those whose SPIR-V changed are built again, the others are kept. On a compile or build
    /// error the old pipelines stay and the error says which file and line; on success the
    /// replaced ones are destroyed once the device is idle. Returns how many were rebuilt.
    pub fn reload_shaders(&mut self, dir: &Path) -> Result<usize> {
        let pipelines = RefCell::new(Pipelines::reloading(dir, self.pipelines.get_mut()));
        let setup = PassSetup {
            ctx: &self.ctx,
            pipelines: &pipelines,
            samplers: &self.samplers,
            hdr_format: self.hdr_format,
        };
        let passes = Passes::new(&setup);
        let pipelines = pipelines.into_inner();
        let passes = match passes {
            Ok(passes) => passes,
            Err(e) => {
                pipelines.abandon_reload(&self.ctx);
                return Err(e);
            }
        };
        if let Err(e) = unsafe { self.ctx.device.device_wait_idle() } {
            pipelines.abandon_reload(&self.ctx);
            return Err(e.into());
        }
        let old = std::mem::replace(self.pipelines.get_mut(), pipelines);
        let rebuilt = self.pipelines.get_mut().finish_reload(&self.ctx, old);
        self.passes = passes;
        Ok(rebuilt)
    }

    /// How many pipelines the passes use.
    pub fn pipeline_count(&self) -> usize {
        self.pipelines.borrow().len()
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        let ctx = &self.ctx;
        unsafe {
            let _ = ctx.device.device_wait_idle();
        }
        self.pipelines.get_mut().destroy(ctx);
        self.white_texture.destroy(ctx);
        self.fallback_shadow_map.destroy(ctx);
        self.fallback_tile_masks.destroy(ctx);
        self.samplers.destroy(ctx);
    }
}

/// The samplers; on failure, destroys those already made.
fn create_samplers(ctx: &Context) -> Result<Samplers> {
    let base = vk::SamplerCreateInfo::default()
        .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
        .max_lod(0.0);
    let linear = base
        .mipmap_mode(vk::SamplerMipmapMode::LINEAR)
        .max_lod(vk::LOD_CLAMP_NONE)
        .mag_filter(vk::Filter::LINEAR)
        .min_filter(vk::Filter::LINEAR)
        .address_mode_u(vk::SamplerAddressMode::REPEAT)
        .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE);
    let nearest = base
        .mag_filter(vk::Filter::NEAREST)
        .min_filter(vk::Filter::NEAREST)
        .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE);
    let shadow = nearest
        .compare_enable(true)
        .compare_op(vk::CompareOp::LESS_OR_EQUAL);
    let linear_clamp = nearest
        .mag_filter(vk::Filter::LINEAR)
        .min_filter(vk::Filter::LINEAR);
    // Linear filtering of RG32F is optional in Vulkan; without it the moments are point
    // sampled (their box filter already smooths them).
    let moments_filter = unsafe {
        ctx.instance
            .get_physical_device_format_properties(ctx.physical_device, formats::MOMENTS)
    }
    .optimal_tiling_features
    .contains(vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR);
    let moments = if moments_filter {
        linear_clamp
    } else {
        nearest
    };
    let mut made = Vec::new();
    for info in [linear, nearest, shadow, linear_clamp, moments] {
        match unsafe { ctx.device.create_sampler(&info, None) } {
            Ok(sampler) => made.push(sampler),
            Err(e) => {
                for sampler in made {
                    unsafe { ctx.device.destroy_sampler(sampler, None) };
                }
                return Err(e.into());
            }
        }
    }
    Ok(Samplers {
        linear: made[0],
        nearest: made[1],
        shadow: made[2],
        linear_clamp: made[3],
        moments: made[4],
    })
}

/// A 1x1, one-layer depth array cleared to 1 and left in `READ_ONLY_OPTIMAL`.
fn cleared_depth_array(ctx: &Context) -> Result<Image> {
    // A 2D_ARRAY view: the shader samples a sampler2DArrayShadow.
    let image = Image::array(
        ctx,
        "fallback shadow map",
        formats::SHADOW,
        vk::Extent2D {
            width: 1,
            height: 1,
        },
        1,
        vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
    )?;
    ctx.run_commands(|cmd| unsafe {
        let barrier = |old, new, src_stage, src_access, dst_stage, dst_access| {
            vk::ImageMemoryBarrier2::default()
                .src_stage_mask(src_stage)
                .src_access_mask(src_access)
                .dst_stage_mask(dst_stage)
                .dst_access_mask(dst_access)
                .old_layout(old)
                .new_layout(new)
                .image(image.image)
                .subresource_range(depth_range())
        };
        let to_clear = [barrier(
            vk::ImageLayout::UNDEFINED,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            vk::PipelineStageFlags2::NONE,
            vk::AccessFlags2::NONE,
            vk::PipelineStageFlags2::CLEAR,
            vk::AccessFlags2::TRANSFER_WRITE,
        )];
        ctx.device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().image_memory_barriers(&to_clear),
        );
        ctx.device.cmd_clear_depth_stencil_image(
            cmd,
            image.image,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            &vk::ClearDepthStencilValue {
                depth: 1.0,
                stencil: 0,
            },
            &[depth_range()],
        );
        let to_read = [barrier(
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            vk::ImageLayout::READ_ONLY_OPTIMAL,
            vk::PipelineStageFlags2::CLEAR,
            vk::AccessFlags2::TRANSFER_WRITE,
            vk::PipelineStageFlags2::FRAGMENT_SHADER,
            vk::AccessFlags2::SHADER_SAMPLED_READ,
        )];
        ctx.device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().image_memory_barriers(&to_read),
        );
    })?;
    Ok(image)
}

fn depth_range() -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::DEPTH,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: 1,
    }
}
