//! Coverage: the share of each output pixel that the scene's geometry covers, counted on a
//! finer grid than the G-buffer's samples, and the resolve that weighs a pixel's geometry and
//! background by it (`shaders/coverage_resolve.frag` says why and how).
//!
//! The coverage pass draws the G-buffer's meshes (the same copies, culled alike, under the
//! same projection less an accumulated frame's jitter, `coverage.vert`, so their outlines
//! agree) into an R8 image at [`COVERAGE_RATE`] times the
//! output size, with no depth test and no shading: lavapipe's cost of it is rasterisation
//! alone. Where the device's images cannot be [`COVERAGE_RATE`] times the output size, the
//! rate drops to what fits; where that is no finer than the G-buffer's samples (supersampling
//! of [`COVERAGE_RATE`] or more), neither pass runs.

use anyhow::Result;
use ash::vk;
use probelight_graph::{ClearValue, ImageDesc, ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::gbuffer::{GBuffer, GBufferLayout};
use super::{draw_gbuffer_copy, FrameBindings, MeshDraw, PassSetup};
use crate::vk::pipeline::{bind, Blend, Pipeline, PipelineDesc, VertexInput};
use crate::vk::RecordCtx;

/// Coverage samples per output pixel and axis, where the device's images are that large: 16
/// per pixel, the outline's coverage in steps of 1/16.
pub const COVERAGE_RATE: u32 = 4;

/// The frames of an accumulated mean that get the coverage pass. Its image is biased where a
/// pixel borrows from its neighbours; the mean's jittered samples are not, and resolve the
/// outline by themselves as they add up. Measured (`render --accumulate K --no-glow`, 64
/// lights, relMSE after 4 / 16 frames; coverage in none of them, in every one, in the first
/// four): studio 0.00610 / 0.00267, 0.00470 / 0.00295, 0.00470 / 0.00258; bunny 0.00163 /
/// 0.000351, 0.00157 / 0.000409, 0.00157 / 0.000339; sunrise 0.000693 / 0.000188, 0.000547 /
/// 0.000204, 0.000547 / 0.000179.
pub const COVERED_FRAMES: u32 = 4;

/// The format the coverage pass writes: 1 = covered.
const COVERAGE_FORMAT: vk::Format = vk::Format::R8_UNORM;

/// The coverage rate a frame of `width` x `height` at supersampling `ssaa` gets on a device
/// whose render targets may be `max_dimension` texels wide (`largest_attachment_side`), or
/// `None` where its G-buffer samples are as fine (or finer) than what fits.
pub fn coverage_rate(width: u32, height: u32, ssaa: u32, max_dimension: u32) -> Option<u32> {
    let fits = max_dimension / width.max(height).max(1);
    let rate = COVERAGE_RATE.min(fits);
    (rate > ssaa.max(1)).then_some(rate)
}

#[derive(Clone, Copy)]
pub struct CoveragePass {
    raster: Pipeline,
    hdr_format: vk::Format,
}

impl CoveragePass {
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let raster = setup.pipeline(&PipelineDesc {
            name: "coverage",
            vertex_shader: "coverage.vert",
            fragment_shader: Some("coverage.frag"),
            push_constant_bytes: 0,
            vertex_input: VertexInput::MeshPositions,
            color_formats: &[COVERAGE_FORMAT],
            depth_format: None,
            depth_compare: None,
            depth_write: false,
            blend: Blend::Replace,
            dynamic_depth_bias: false,
            dynamic_cull_mode: true,
            front_face: vk::FrontFace::COUNTER_CLOCKWISE,
            specialization: &[],
        })?;
        Ok(CoveragePass {
            raster,
            hdr_format: setup.hdr_format,
        })
    }

    /// Declares the coverage of `meshes` at `rate` times the output size, then its resolve:
    /// `resolved` (output size) with each outline pixel re-weighed, from `samples` (each
    /// sample's radiance at `ssaa` times the output size; `resolved` itself without
    /// supersampling) and the `gbuffer` they were shaded from. Returns the new output-sized
    /// image.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &self,
        setup: &PassSetup,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        meshes: &[MeshDraw],
        rate: u32,
        resolved: &ImageHandle,
        samples: &ImageHandle,
        gbuffer: &GBuffer,
        ssaa: u32,
    ) -> Result<ImageHandle> {
        // The resolve's loops, specialised to this frame's sample counts, are unrolled.
        let paper = gbuffer.layout == GBufferLayout::Paper;
        let resolve = setup.pipeline(&PipelineDesc {
            specialization: &[(0, ssaa), (1, rate), (2, paper as u32)],
            ..PipelineDesc::fullscreen(
                "coverage resolve",
                "coverage_resolve.frag",
                &[self.hdr_format],
            )
        })?;
        let coverage = graph.create_image(
            "coverage",
            ImageDesc::output_relative(COVERAGE_FORMAT, rate as f32),
        );
        let mut pass = BoundPass::graphics(graph, "coverage");
        pass.uniform(bindings.frame);
        let coverage = pass.color(coverage, LoadOp::Clear(ClearValue::Color([0.0; 4])));
        let (raster, meshes) = (self.raster, meshes.to_vec());
        pass.record(move |rec, descriptors| {
            rec.set_full_viewport();
            bind(
                &rec.device,
                &rec.push_descriptor,
                rec.cmd,
                &raster,
                descriptors,
            );
            for mesh in &meshes {
                draw_gbuffer_copy(rec, mesh);
            }
        });

        let target = graph.create_image(
            "hdr_covered",
            ImageDesc::output_relative(self.hdr_format, 1.0),
        );
        let nearest = bindings.samplers.nearest;
        let mut pass = BoundPass::graphics(graph, "coverage_resolve");
        pass.sample(resolved, nearest)
            .sample(samples, nearest)
            .sample(&gbuffer.depth, nearest)
            .sample(&coverage, nearest)
            .sample(&gbuffer.albedo_metallic, nearest)
            .sample(&gbuffer.normal_roughness, nearest);
        let target = pass.color(target, LoadOp::DontCare);
        pass.draw_fullscreen(resolve, ());
        Ok(target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_is_finer_than_the_samples_and_fits_the_device() {
        assert_eq!(coverage_rate(256, 256, 1, 16384), Some(4));
        assert_eq!(coverage_rate(256, 256, 2, 16384), Some(4));
        assert_eq!(coverage_rate(256, 256, 3, 16384), Some(4));
        assert_eq!(coverage_rate(256, 256, 4, 16384), None);
        // 5000 px wide: 3 coverage samples per axis fit 16384, 4 would not.
        assert_eq!(coverage_rate(5000, 1000, 1, 16384), Some(3));
        assert_eq!(coverage_rate(5000, 1000, 3, 16384), None);
        assert_eq!(coverage_rate(9000, 1000, 1, 16384), None);
    }
}
