//! Pre-filtered shadow maps (`--shadow-filter moments`): variance shadow maps (Donnelly and
//! Lauritzen 2006). Two passes turn a batch's depth maps into their moments (d, d^2),
//! box-filtered over each map's penumbra (`shadow_moments.frag`): `shadow_moments_h_i` filters
//! the rows of the depth maps into a transient array, `shadow_moments_v_i` its columns into the
//! array the light batch samples with one bilinear tap (`light_batch.frag:
//! moment_visibility`), instead of the blocker search and comparison taps of PCF.

use std::ops::Range;

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageDesc, ImageExtent, ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::{FrameBindings, PassSetup};
use crate::vk::binding::draw_fullscreen_layers;
use crate::vk::pipeline::{Pipeline, PipelineDesc};
use crate::vk::RecordCtx;

/// How the light batches filter a shadow map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShadowFilter {
    /// Comparison taps spread over a penumbra estimated per pixel by a blocker search
    /// (percentage-closer soft shadows).
    #[default]
    Pcf = 0,
    /// Moments filtered once per map (variance shadow maps), one tap per lookup.
    Moments = 1,
}

impl ShadowFilter {
    /// Bytes per texel of what a kept shadow map holds: D16 depths, or RG32F moments.
    pub fn kept_texel_bytes(self) -> u64 {
        match self {
            ShadowFilter::Pcf => 2,
            ShadowFilter::Moments => 8,
        }
    }

    /// Bytes per texel a light batch's maps take while it runs: the depths, and with moments
    /// the filter's two RG32F arrays as well.
    pub fn batch_texel_bytes(self) -> u64 {
        match self {
            ShadowFilter::Pcf => 2,
            ShadowFilter::Moments => 2 + 8 + 8,
        }
    }
}

impl std::str::FromStr for ShadowFilter {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "pcf" => Ok(ShadowFilter::Pcf),
            "moments" => Ok(ShadowFilter::Moments),
            other => Err(format!("expected pcf or moments, got '{other}'")),
        }
    }
}

/// The moments' format.
const MOMENTS_FORMAT: vk::Format = super::formats::MOMENTS;

/// The moments of `layers` maps of `resolution`^2.
pub fn moments_desc(resolution: u32, layers: u32) -> ImageDesc {
    ImageDesc {
        format: MOMENTS_FORMAT,
        extent: ImageExtent::Absolute {
            width: resolution,
            height: resolution,
        },
        layers,
        mip_levels: 1,
    }
}

/// The moments of the depth maps `depths`.
fn moments_desc_like(depths: &ImageDesc) -> ImageDesc {
    let ImageExtent::Absolute { width, .. } = depths.extent else {
        unreachable!("shadow maps have an absolute size")
    };
    moments_desc(width, depths.layers)
}

/// The two filter passes' pipelines (`FROM_DEPTH` on and off).
#[derive(Clone, Copy)]
pub struct ShadowMomentsPass {
    rows: Pipeline,
    columns: Pipeline,
}

impl ShadowMomentsPass {
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let pipeline = |name, from_depth: bool| {
            setup.pipeline(&PipelineDesc {
                vertex_shader: "shadow_moments.vert",
                push_constant_bytes: 4,
                specialization: &[(0, from_depth as u32)],
                ..PipelineDesc::fullscreen(name, "shadow_moments.frag", &[MOMENTS_FORMAT])
            })
        };
        Ok(ShadowMomentsPass {
            rows: pipeline("shadow_moments (rows, from depth)", true)?,
            columns: pipeline("shadow_moments (columns)", false)?,
        })
    }

    /// Declares the filtered moments of `depth_maps` (a depth array of `resolution`^2 whose
    /// layer 0 is the frame's map `maps.start`); returns the moments array, laid out alike.
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        depth_maps: &ImageHandle,
        maps: Range<u32>,
        batch_index: u32,
    ) -> ImageHandle {
        let desc = moments_desc_like(graph.image_desc(depth_maps));
        let moments = graph.create_image(&format!("shadow_moments_{batch_index}"), desc);
        self.add_into(graph, bindings, depth_maps, maps, moments, batch_index)
    }

    /// Like [`ShadowMomentsPass::add`], into `moments` (e.g. a `ShadowCache`'s image).
    pub fn add_into(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        depth_maps: &ImageHandle,
        maps: Range<u32>,
        moments: ImageHandle,
        batch_index: u32,
    ) -> ImageHandle {
        let desc = moments_desc_like(graph.image_desc(depth_maps));
        let rows = graph.create_image(&format!("shadow_moment_rows_{batch_index}"), desc);
        let rows = self.filter(graph, bindings, "h", depth_maps, rows, &maps, batch_index);
        self.filter(graph, bindings, "v", &rows, moments, &maps, batch_index)
    }

    /// One of the two passes: filters `source` along rows ("h", from the depths) or columns
    /// ("v") into `target`, one instance per layer.
    #[allow(clippy::too_many_arguments)]
    fn filter(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        axis: &str,
        source: &ImageHandle,
        target: ImageHandle,
        maps: &Range<u32>,
        batch_index: u32,
    ) -> ImageHandle {
        let pipeline = if axis == "h" { self.rows } else { self.columns };
        let layers = graph.image_desc(source).layers;
        let first_map = maps.start;
        let mut pass = BoundPass::graphics(graph, &format!("shadow_moments_{axis}_{batch_index}"));
        pass.sample_array(source, bindings.samplers.nearest)
            .texel_buffer(bindings.shadow_maps);
        let target = pass.color(target, LoadOp::DontCare);
        pass.record(move |rec, descriptors| {
            draw_fullscreen_layers(rec, &pipeline, descriptors, Some(&first_map), layers);
        });
        target
    }
}
