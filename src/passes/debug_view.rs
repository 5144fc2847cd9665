//! Debug views: one G-buffer target (the paper's Figure 3: depth, normals, base colour,
//! roughness and metallic, the environment's reflection) or one shadow map, drawn in place of
//! the tone-mapped image (`render --debug-view NAME`, the window's overlay).

use std::fmt;
use std::str::FromStr;

use anyhow::Result;
use probelight_graph::{ImageDesc, ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::gbuffer::{GBuffer, GBufferLayout};
use super::glow::MAX_GLOW_LEVELS;
use super::light_tiles::TileMasks;
use super::{formats, FrameBindings, PassSetup};
use crate::vk::pipeline::{Pipeline, PipelineDesc};
use crate::vk::RecordCtx;

/// What a debug view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DebugView {
    Depth,
    Normal,
    /// The plane of the triangle under each sample (the lean layout's fourth target; the
    /// paper layout shows its shading normal).
    FacetNormal,
    BaseColour,
    RoughnessMetallic,
    Reflection,
    /// The raw depths of one shadow map.
    ShadowMap(u32),
    /// One level of the glow (from 1, the finest), tone-mapped.
    GlowLevel(u32),
    /// The share of the first light batch's shadow maps that each tile looks up
    /// (`super::light_tiles`): white every map, black none.
    ShadowLookups,
}

impl DebugView {
    /// The G-buffer views (the shadow map's takes an index).
    pub const GBUFFER: [DebugView; 6] = [
        DebugView::Depth,
        DebugView::Normal,
        DebugView::FacetNormal,
        DebugView::BaseColour,
        DebugView::RoughnessMetallic,
        DebugView::Reflection,
    ];

    /// The shader's mode number (`debug_view.frag`).
    fn mode(self) -> u32 {
        match self {
            DebugView::Depth => 0,
            DebugView::Normal => 1,
            DebugView::BaseColour => 2,
            DebugView::RoughnessMetallic => 3,
            DebugView::Reflection => 4,
            DebugView::ShadowMap(_) => 5,
            DebugView::GlowLevel(_) => 6,
            DebugView::ShadowLookups => 7,
            DebugView::FacetNormal => 8,
        }
    }
}

impl fmt::Display for DebugView {
    /// The command line's name: `depth`, ..., `shadow-map:N`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DebugView::Depth => f.write_str("depth"),
            DebugView::Normal => f.write_str("normal"),
            DebugView::FacetNormal => f.write_str("facet-normal"),
            DebugView::BaseColour => f.write_str("base-colour"),
            DebugView::RoughnessMetallic => f.write_str("roughness-metallic"),
            DebugView::Reflection => f.write_str("reflection"),
            DebugView::ShadowMap(map) => write!(f, "shadow-map:{map}"),
            DebugView::GlowLevel(level) => write!(f, "glow-level:{level}"),
            DebugView::ShadowLookups => f.write_str("shadow-lookups"),
        }
    }
}

impl FromStr for DebugView {
    type Err = String;

    fn from_str(name: &str) -> Result<Self, String> {
        if let Some(map) = name.strip_prefix("shadow-map:") {
            return map
                .parse()
                .map(DebugView::ShadowMap)
                .map_err(|_| format!("'{map}' is not a shadow-map index"));
        }
        if let Some(level) = name.strip_prefix("glow-level:") {
            return match level.parse() {
                Ok(level @ 1..=MAX_GLOW_LEVELS) => Ok(DebugView::GlowLevel(level)),
                _ => Err(format!(
                    "'{level}' is not a glow level (1 to {MAX_GLOW_LEVELS})"
                )),
            };
        }
        DebugView::GBUFFER
            .into_iter()
            .chain([DebugView::ShadowLookups])
            .find(|v| v.to_string() == name)
            .ok_or_else(|| {
                format!("unknown debug view '{name}' (expected depth, normal, facet-normal, base-colour, roughness-metallic, reflection, shadow-map:N, glow-level:N or shadow-lookups)")
            })
    }
}

/// The push constants of `debug_view.frag`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ViewConstants {
    mode: u32,
    layer: u32,
    paper_layout: u32,
    map_count: u32,
    tile_side: u32,
    ssaa: u32,
}

#[derive(Clone, Copy)]
pub struct DebugViewPass {
    pipeline: Pipeline,
}

impl DebugViewPass {
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let pipeline = setup.pipeline(&PipelineDesc {
            push_constant_bytes: std::mem::size_of::<ViewConstants>() as u32,
            ..PipelineDesc::fullscreen("debug view", "debug_view.frag", &[formats::LDR])
        })?;
        Ok(DebugViewPass { pipeline })
    }

    /// Draws `view` of `gbuffer` (or of `shadow_maps`, without them or for a map index past
    /// their layers the bindings' fallback shadow map; or of `glow_level`; or of the first
    /// batch's `lookups`: its maps and their tile masks, without masks the fallback masks)
    /// into a new LDR image at output size (`ssaa` G-buffer samples per pixel and axis).
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        (gbuffer, shadow_maps, glow_level): (&GBuffer, Option<&ImageHandle>, Option<&ImageHandle>),
        (lookups, ssaa): (&ShadowLookups, u32),
        view: DebugView,
    ) -> ImageHandle {
        let ldr = graph.create_image("ldr", ImageDesc::output_relative(formats::LDR, 1.0));
        let layers = shadow_maps.map_or(0, |maps| graph.image_desc(maps).layers);
        let nearest = bindings.samplers.nearest;
        let mut pass = BoundPass::graphics(graph, "debug_view");
        pass.uniform(bindings.frame)
            .sample(&gbuffer.depth, nearest)
            .sample(&gbuffer.albedo_metallic, nearest)
            .sample(&gbuffer.normal_roughness, nearest)
            .sample(&gbuffer.reflection, nearest);
        let layer = match (view, shadow_maps) {
            (DebugView::ShadowMap(map), Some(maps)) if map < layers => {
                pass.sample_array(maps, nearest);
                map
            }
            _ => {
                pass.texture(bindings.fallback_shadow_map, nearest);
                0
            }
        };
        // Binding 6 is read only by the glow view; the reflection fills it otherwise.
        let glow = glow_level.unwrap_or(&gbuffer.reflection);
        pass.sample(glow, bindings.samplers.linear_clamp);
        match &lookups.tiles {
            Some(tiles) => pass.sample(&tiles.lookups, nearest),
            None => pass.texture(bindings.fallback_tile_masks, nearest),
        };
        pass.sample(&gbuffer.fourth, nearest);
        pass.texel_buffer(bindings.shadow_maps);
        let ldr = pass.color(ldr, LoadOp::DontCare);
        let constants = ViewConstants {
            mode: view.mode(),
            layer,
            paper_layout: u32::from(gbuffer.layout == GBufferLayout::Paper),
            map_count: lookups.maps,
            tile_side: lookups.tiles.as_ref().map_or(0, |t| t.tile_side),
            ssaa: ssaa.max(1),
        };
        pass.draw_fullscreen(self.pipeline, constants);
        ldr
    }
}

/// What the first light batch looks up: its number of shadow maps, and their tile masks
/// (`None`: no culling, every map everywhere).
#[derive(Clone, Debug, Default)]
pub struct ShadowLookups {
    pub maps: u32,
    pub tiles: Option<TileMasks>,
}

#[cfg(test)]
mod tests {
    use super::DebugView;

    #[test]
    fn names_round_trip() {
        for view in DebugView::GBUFFER.into_iter().chain([
            DebugView::ShadowMap(7),
            DebugView::GlowLevel(3),
            DebugView::ShadowLookups,
        ]) {
            assert_eq!(view.to_string().parse::<DebugView>(), Ok(view));
        }
        assert!("shadow-map:x".parse::<DebugView>().is_err());
        assert!("glow-level:0".parse::<DebugView>().is_err());
        assert!("glow-level:9".parse::<DebugView>().is_err());
        assert!("albedo"
            .parse::<DebugView>()
            .unwrap_err()
            .contains("expected depth"));
    }
}
