//! Shadow maps: the depth maps of one light batch rendered in one pass into one depth 2D-array
//! image, layer i for the batch's map i (instanced draws, `gl_Layer` from the vertex shader),
//! each into the corner of its layer that its resolution takes; only that corner and the
//! margin a lookup reaches around it are cleared first. Which lights share a map, and each
//! map's projection: `crate::shadows`. Depth bias is slope-scaled here and completed by a
//! normal offset in the light-batch shader; a scene's `render.shadow_bias` scales both (0
//! shows the acne they prevent).

use std::ops::Range;

use anyhow::Result;
use ash::vk;
use probelight_graph::{
    ImageDesc, ImageExtent, ImageHandle, ImageState, LoadOp, Persistent, RenderGraph,
};

use super::bound::BoundPass;
use super::shadow_moments::{self, ShadowFilter};
use super::PassSetup;
use super::{cull_mode, formats, FrameBindings, MeshDraw};
use crate::vk::pipeline::{bind, push_constants, Blend, Pipeline, PipelineDesc, VertexInput};
use crate::vk::{Context, Image, RecordCtx};

/// The widest penumbra the light batch filters, in texels (`MAX_PENUMBRA_TEXELS` of
/// `lights.glsl`: a test keeps the two equal).
const MAX_PENUMBRA_TEXELS: u32 = 16;

/// How far past the corner a map renders into (`shadow.vert`) a lookup of it may read, in
/// texels: the light batch's PCF taps lie up to `MAX_PENUMBRA_TEXELS` times its radius (1;
/// here up to 2) from the point's texel, plus the texel a tap falls into. The pass clears this
/// margin with the corner.
pub const LOOKUP_REACH_TEXELS: u32 = 2 * MAX_PENUMBRA_TEXELS + 2;

/// Raster depth bias at `render.shadow_bias = 1`: constant (in the depth format's smallest
/// steps) and slope factor. With the light batch's normal offset these keep a plane lit
/// without acne and a contact shadow attached (`tests/shadows.rs`).
const DEPTH_BIAS_CONSTANT: f32 = 1.25;
const DEPTH_BIAS_SLOPE: f32 = 1.75;

#[derive(Clone, Copy)]
pub struct ShadowPass {
    pipeline: Pipeline,
}

impl ShadowPass {
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let pipeline = setup.pipeline(&PipelineDesc {
            name: "shadow",
            vertex_shader: "shadow.vert",
            fragment_shader: None,
            push_constant_bytes: 4,
            vertex_input: VertexInput::Positions,
            color_formats: &[],
            depth_format: Some(formats::SHADOW),
            depth_compare: Some(vk::CompareOp::LESS_OR_EQUAL),
            depth_write: true,
            blend: Blend::Replace,
            dynamic_depth_bias: true,
            dynamic_cull_mode: true,
            // The maps' orthographic projection keeps y up (`shadows::fit_projection`), so a
            // face turned toward the light winds clockwise in the framebuffer.
            front_face: vk::FrontFace::CLOCKWISE,
            specialization: &[],
        })?;
        Ok(ShadowPass { pipeline })
    }

    /// Declares the shadow maps `maps` (those of one light batch): an array with one layer per
    /// map, layer 0 for `maps.start`. Each batch has its own array, alive only until its
    /// light-batch pass has read it, so the graph can give every batch the same memory.
    /// `shares`: the side of the corner each map renders into, as a share of its layer's
    /// (`SceneGpu::shadow_map_shares`).
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        meshes: &[MeshDraw],
        resolution: u32,
        maps: Range<u32>,
        shares: &[f32],
        batch_index: u32,
    ) -> ImageHandle {
        let name = format!("shadow_maps_{batch_index}");
        let array = graph.create_image(&name, array_desc(resolution, maps.len() as u32));
        self.add_into(graph, bindings, meshes, &name, (maps, shares), array)
    }

    /// Declares pass `name` rendering shadow maps `maps` (their corners' `shares`) into
    /// `array` (layer 0 for `maps.start`), e.g. a [`ShadowCache`]'s image.
    pub fn add_into(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        meshes: &[MeshDraw],
        name: &str,
        (maps, shares): (Range<u32>, &[f32]),
        array: ImageHandle,
    ) -> ImageHandle {
        let ImageExtent::Absolute {
            width: resolution, ..
        } = graph.image_desc(&array).extent
        else {
            unreachable!("shadow maps have an absolute size")
        };
        let mut pass = BoundPass::graphics(graph, name);
        pass.texel_buffer(bindings.shadow_maps);
        // Not a clear of the whole array: only what the lookups read, each map's corner and
        // LOOKUP_REACH_TEXELS around it, is set to the far plane. Lavapipe clears texel by
        // texel on one thread, and a dim light's map covers a small corner of its layer: on
        // the default scene the clear was two thirds of the pass.
        let array = pass.depth(array, LoadOp::DontCare);
        let far_rects = far_rects(shares, resolution);
        let pipeline = self.pipeline;
        let casters: Vec<MeshDraw> = meshes.iter().copied().filter(|m| m.casts_shadow).collect();
        let bias = bindings.shadow_bias;
        pass.record(move |rec, descriptors| {
            let far = vk::ClearAttachment {
                aspect_mask: vk::ImageAspectFlags::DEPTH,
                color_attachment: 0,
                clear_value: vk::ClearValue {
                    depth_stencil: vk::ClearDepthStencilValue {
                        depth: 1.0,
                        stencil: 0,
                    },
                },
            };
            unsafe {
                rec.device
                    .cmd_clear_attachments(rec.cmd, &[far], &far_rects)
            };
            rec.set_full_viewport();
            bind(
                &rec.device,
                &rec.push_descriptor,
                rec.cmd,
                &pipeline,
                descriptors,
            );
            push_constants(&rec.device, rec.cmd, &pipeline, &maps.start);
            unsafe {
                rec.device.cmd_set_depth_bias(
                    rec.cmd,
                    DEPTH_BIAS_CONSTANT * bias,
                    0.0,
                    DEPTH_BIAS_SLOPE * bias,
                );
            }
            for mesh in &casters {
                unsafe {
                    rec.device
                        .cmd_set_cull_mode(rec.cmd, cull_mode(mesh.cull_shadow_back_faces));
                    rec.device
                        .cmd_bind_vertex_buffers(rec.cmd, 0, &[mesh.shadow_vertices], &[0]);
                    rec.device.cmd_bind_index_buffer(
                        rec.cmd,
                        mesh.shadow_indices,
                        0,
                        vk::IndexType::UINT32,
                    );
                    rec.device.cmd_draw_indexed(
                        rec.cmd,
                        mesh.shadow_index_count,
                        maps.len() as u32,
                        0,
                        0,
                        0,
                    );
                }
            }
        });
        array
    }
}

/// Per layer, the part a lookup of its map reads: the corner of `share` of the layer's side
/// (`shares[layer]`) and `LOOKUP_REACH_TEXELS` around it.
fn far_rects(shares: &[f32], resolution: u32) -> Vec<vk::ClearRect> {
    shares
        .iter()
        .zip(0..)
        .map(|(&share, layer)| {
            let corner = (share * resolution as f32).ceil() as u32;
            let side = (corner + LOOKUP_REACH_TEXELS).min(resolution);
            vk::ClearRect {
                rect: vk::Rect2D {
                    offset: vk::Offset2D { x: 0, y: 0 },
                    extent: vk::Extent2D {
                        width: side,
                        height: side,
                    },
                },
                base_array_layer: layer,
                layer_count: 1,
            }
        })
        .collect()
}

fn array_desc(resolution: u32, layers: u32) -> ImageDesc {
    ImageDesc {
        format: formats::SHADOW,
        extent: ImageExtent::Absolute {
            width: resolution,
            height: resolution,
        },
        layers,
        mip_levels: 1,
    }
}

/// What a frame's shadow maps are made from: while it is unchanged (the camera moved, the
/// exposure changed), a [`ShadowCache`] keeps them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShadowKey {
    /// `SceneGpu::shadow_generation`: the lights, their maps' projections and the geometry.
    pub generation: u64,
    pub resolution: u32,
    pub maps: u32,
}

/// Every shadow map of a scene in one image that outlives the frame (`probelight view`): a
/// frame whose [`ShadowKey`] is the one the maps were rendered for declares no shadow pass.
/// With [`ShadowFilter::Moments`] the image holds the maps' filtered moments (what the light
/// batches read), and the depths they are made from are transient.
pub struct ShadowCache {
    pub maps: Persistent<ShadowKey>,
    pub filter: ShadowFilter,
    image: Image,
}

impl ShadowCache {
    /// Room for `maps` maps of `resolution`^2, as `filter` reads them.
    pub fn new(ctx: &Context, resolution: u32, maps: u32, filter: ShadowFilter) -> Result<Self> {
        let desc = match filter {
            ShadowFilter::Pcf => array_desc(resolution, maps.max(1)),
            ShadowFilter::Moments => shadow_moments::moments_desc(resolution, maps.max(1)),
        };
        let usage = match filter {
            ShadowFilter::Pcf => vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            ShadowFilter::Moments => vk::ImageUsageFlags::COLOR_ATTACHMENT,
        };
        let image = Image::array(
            ctx,
            "shadow_maps",
            desc.format,
            vk::Extent2D {
                width: resolution,
                height: resolution,
            },
            maps.max(1),
            usage | vk::ImageUsageFlags::SAMPLED,
        )?;
        let sampled = ImageState {
            layout: vk::ImageLayout::READ_ONLY_OPTIMAL,
            stage: vk::PipelineStageFlags2::FRAGMENT_SHADER,
            access: vk::AccessFlags2::SHADER_SAMPLED_READ,
        };
        Ok(ShadowCache {
            maps: Persistent::new("shadow_maps", desc, sampled),
            filter,
            image,
        })
    }

    /// Whether it holds `maps` maps of `resolution`^2 as `filter` reads them.
    pub fn fits(&self, resolution: u32, maps: u32, filter: ShadowFilter) -> bool {
        let desc = self.maps.desc();
        self.filter == filter
            && desc.layers == maps.max(1)
            && desc.extent
                == ImageExtent::Absolute {
                    width: resolution,
                    height: resolution,
                }
    }

    /// The image and its (array) view, for `Imports`.
    pub fn image(&self) -> (vk::Image, vk::ImageView) {
        (self.image.image, self.image.view)
    }

    pub fn destroy(&mut self, ctx: &Context) {
        self.image.destroy(ctx);
    }
}

#[cfg(test)]
mod tests {
    use super::{far_rects, LOOKUP_REACH_TEXELS, MAX_PENUMBRA_TEXELS};

    #[test]
    fn far_rects_cover_each_corner_and_the_lookups_reach_within_the_layer() {
        let rects = far_rects(&[1.0, 0.5, 0.25, 0.0005], 1024);
        let sides: Vec<(u32, u32, u32)> = rects
            .iter()
            .map(|r| {
                (
                    r.rect.extent.width,
                    r.rect.extent.height,
                    r.base_array_layer,
                )
            })
            .collect();
        let reach = LOOKUP_REACH_TEXELS;
        assert_eq!(
            sides,
            [
                (1024, 1024, 0),
                (512 + reach, 512 + reach, 1),
                (256 + reach, 256 + reach, 2),
                (1 + reach, 1 + reach, 3)
            ]
        );
        assert!(rects
            .iter()
            .all(|r| r.layer_count == 1 && r.rect.offset.x == 0 && r.rect.offset.y == 0));
    }

    /// The margin follows the widest penumbra the light batch filters (`lights.glsl`).
    #[test]
    fn the_margin_follows_the_shaders_widest_penumbra() {
        let lights = include_str!("../../shaders/include/lights.glsl");
        let widest: f32 = crate::vk::shaders::declared_constant(lights, "MAX_PENUMBRA_TEXELS")
            .expect("lights.glsl declares MAX_PENUMBRA_TEXELS");
        assert_eq!(MAX_PENUMBRA_TEXELS, widest as u32);
    }
}
