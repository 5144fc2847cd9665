//! The light batch's tiles (`shaders/light_tiles.frag`): for each tile of the G-buffer, two
//! 128-bit masks of a light batch's shadow maps: the maps with a light that faces one of the
//! tile's normals, and of those the maps that can find any of its pixels in shadow. The light
//! batch shades only the first maps' lights and looks only the second up: a map none of whose
//! lights faces the tile adds nothing there, and one whose casters lie beside or behind the
//! tile's receivers can only answer "lit".
//!
//! Why a pass of its own rather than a test per pixel: lavapipe runs the code of a branch for
//! every pixel of a group whether or not a pixel takes it, so a per-pixel test saves nothing,
//! while a loop over the maps a whole tile needs runs fewer times. On the default scene at
//! 256 x 256 a ground pixel's tile looks up 15 of the 32 maps, a pixel of the spot 26 (the spot
//! is its own caster, so only its back-facing lights' maps drop out); the window's light batch
//! took 0.76-0.88x the time (`tools/accuracy_report.md`, "Shadow lookups culled per tile").

use std::ops::Range;

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageDesc, ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::gbuffer::{GBuffer, GBufferLayout};
use super::{FrameBindings, PassSetup};
use crate::vk::pipeline::{Pipeline, PipelineDesc};
use crate::vk::RecordCtx;

/// One bit per map of a batch: at most this many maps per light batch (`frame` splits
/// batches that would have more).
pub const MAX_MAPS: u32 = 128;
pub const MASK_FORMAT: vk::Format = vk::Format::R32G32B32A32_UINT;

/// G-buffer samples along a tile's side: about 8, and a multiple of the supersampling factor
/// `ssaa`, so that an edge-aware pass's output pixel (ssaa x ssaa samples) lies in one tile.
pub fn tile_side(ssaa: u32) -> u32 {
    let ssaa = ssaa.max(1);
    ssaa * 8u32.div_ceil(ssaa)
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct TileConstants {
    first: u32,
    count: u32,
    first_map: u32,
    map_count: u32,
    tile_side: u32,
    /// Where the maps' grids of their casters' nearest depths start in the records' buffer.
    caster_cells_first: u32,
}

/// A batch's tile masks and how the light batch reads them.
#[derive(Clone, Debug)]
pub struct TileMasks {
    /// Per tile, the maps to look up.
    pub lookups: ImageHandle,
    /// Per tile, the maps with a light that faces it (a superset of `lookups`).
    pub facing: ImageHandle,
    /// The map of the masks' bit 0.
    pub first_map: u32,
    /// The masks' 32-bit words that hold a map of the batch (bits past them are 0).
    pub words: u32,
    pub tile_side: u32,
}

/// One pipeline per G-buffer layout x (PCF or pre-filtered moments).
#[derive(Clone, Copy)]
pub struct LightTilesPass {
    variants: [Pipeline; 4],
}

fn variant_index(layout: GBufferLayout, moments: bool) -> usize {
    (layout == GBufferLayout::Paper) as usize * 2 + moments as usize
}

impl LightTilesPass {
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let variant = |layout: GBufferLayout, moments: bool| {
            setup.pipeline(&PipelineDesc {
                push_constant_bytes: std::mem::size_of::<TileConstants>() as u32,
                specialization: &[
                    (1, (layout == GBufferLayout::Paper) as u32),
                    (3, moments as u32),
                ],
                ..PipelineDesc::fullscreen(
                    &format!("light_tiles ({layout:?} G-buffer, moments {moments})"),
                    "light_tiles.frag",
                    &[MASK_FORMAT, MASK_FORMAT],
                )
            })
        };
        let mut variants = Vec::with_capacity(4);
        for layout in [GBufferLayout::Lean, GBufferLayout::Paper] {
            for moments in [false, true] {
                variants.push(variant(layout, moments)?);
            }
        }
        let variants = variants
            .try_into()
            .unwrap_or_else(|_| unreachable!("2 x 2 variants"));
        Ok(LightTilesPass { variants })
    }

    /// Declares the masks of the light batch `batch_index` (lights `lights`, shadowed by maps
    /// `maps`, at most [`MAX_MAPS`], looked up as pre-filtered `moments` or by PCF) over a
    /// G-buffer of `gbuffer_size` samples, `ssaa` per output pixel and axis.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        gbuffer: &GBuffer,
        gbuffer_size: (u32, u32),
        ssaa: u32,
        lights: Range<u32>,
        maps: Range<u32>,
        moments: bool,
        batch_index: u32,
    ) -> TileMasks {
        debug_assert!(maps.len() as u32 <= MAX_MAPS, "{maps:?}");
        let tile_side = tile_side(ssaa);
        let mask_desc = ImageDesc::absolute(
            MASK_FORMAT,
            gbuffer_size.0.div_ceil(tile_side),
            gbuffer_size.1.div_ceil(tile_side),
        );
        let lookups = graph.create_image(&format!("tile_lookups_{batch_index}"), mask_desc);
        let facing = graph.create_image(&format!("tile_facing_{batch_index}"), mask_desc);
        let pipeline = self.variants[variant_index(gbuffer.layout, moments)];
        let nearest = bindings.samplers.nearest;
        let mut pass = BoundPass::graphics(graph, &format!("light_tiles_{batch_index}"));
        pass.uniform(bindings.frame)
            .sample(&gbuffer.depth, nearest)
            .sample(&gbuffer.normal_roughness, nearest)
            // The paper's positions; the shader (PAPER_LAYOUT = false) never reads the lean
            // layout's facet normals there.
            .sample(&gbuffer.fourth, nearest)
            .texel_buffer(bindings.lights)
            .texel_buffer(bindings.shadow_maps);
        // Every tile is written.
        let lookups = pass.color(lookups, LoadOp::DontCare);
        let facing = pass.color(facing, LoadOp::DontCare);
        pass.draw_fullscreen(
            pipeline,
            TileConstants {
                first: lights.start,
                count: lights.len() as u32,
                first_map: maps.start,
                map_count: maps.len() as u32,
                tile_side,
                caster_cells_first: bindings.caster_cells_first,
            },
        );
        TileMasks {
            lookups,
            facing,
            first_map: maps.start,
            words: (maps.len() as u32).div_ceil(32),
            tile_side,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::tile_side;

    #[test]
    fn a_tile_holds_whole_output_pixels() {
        for ssaa in 1..=crate::scene::MAX_SSAA {
            let side = tile_side(ssaa);
            assert_eq!(side % ssaa, 0, "ssaa {ssaa}");
            assert!((8..=16).contains(&side), "ssaa {ssaa}: {side}");
        }
    }
}
