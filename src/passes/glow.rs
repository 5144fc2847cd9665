//! Glow, as in the paper: the lit HDR image is downsampled in several steps (1/2, 1/4, ... of
//! the output), each level is blurred vertically then horizontally with a normalised Gaussian,
//! and the blurred levels are added back before tone mapping.
//!
//! Energy accounting: glow here stands for light that the lens (or eye) scatters, so it moves
//! energy instead of creating it. A fraction `strength` of every pixel goes into the glow:
//!
//! ```text
//! out = (1 - strength) * hdr + strength * mean(upsampled blurred levels)
//! ```
//!
//! Every step keeps the mean of the image (box downsampling, normalised blur weights, the level
//! average's weights sum to 1), so a constant image stays constant and the image's energy is
//! unchanged (the blur mirrors at the border; see `glow_blur.frag`). There is no threshold: the whole image
//! glows, and a small strength makes the halo visible only around very bright pixels after
//! tone mapping (a threshold would make the glow's energy depend on where it is cut).
//!
//! ```text
//! hdr ─> down_1 ─> down_2 ─> ... ─> down_L          box filter (ResolvePass)
//!          │         │                │
//!        blur_1    blur_2   ...     blur_L          vertical, then horizontal
//!          └─ up_1 <─┴─ up_2 <─ ... ──┘              running mean, coarsest first
//! hdr ─────────────────────> composite <─ up_1
//! ```

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageDesc, ImageExtent, ImageHandle, LoadOp, RenderGraph};

use super::bound::BoundPass;
use super::resolve::ResolvePass;
use super::FrameBindings;
use super::PassSetup;
use crate::vk::pipeline::{Pipeline, PipelineDesc};
use crate::vk::RecordCtx;

/// Most glow levels (the coarsest is then 1/256 of the output).
pub const MAX_GLOW_LEVELS: u32 = 8;

/// The size of glow level `level` (from 1) relative to the output: half the level before.
fn level_scale(level: u32) -> f32 {
    0.5f32.powi(level as i32)
}

/// Glow parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlowSettings {
    /// Fraction of each pixel's energy scattered into the glow, in [0, 1].
    pub strength: f32,
    /// Number of levels, in [1, MAX_GLOW_LEVELS].
    pub levels: u32,
    /// Standard deviation of each level's Gaussian, in texels of that level, in [0.5, 8].
    pub sigma: f32,
}

impl Default for GlowSettings {
    fn default() -> Self {
        GlowSettings {
            strength: 0.1,
            levels: 5,
            sigma: 2.0,
        }
    }
}

impl GlowSettings {
    /// These settings with every field brought into its range (with a warning).
    fn clamped(&self) -> GlowSettings {
        let clamped = GlowSettings {
            strength: if self.strength.is_nan() {
                0.0
            } else {
                self.strength.clamp(0.0, 1.0)
            },
            levels: self.levels.clamp(1, MAX_GLOW_LEVELS),
            sigma: if self.sigma.is_nan() {
                2.0
            } else {
                self.sigma.clamp(0.5, 8.0)
            },
        };
        if clamped != *self {
            log::warn!("glow settings {self:?} are out of range; using {clamped:?}");
        }
        clamped
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct BlurConstants {
    direction: [i32; 2],
    radius: i32,
    sigma: f32,
}

#[derive(Clone, Copy)]
pub struct GlowPass {
    blur: Pipeline,
    combine: Pipeline,
    /// Bilinear and clamped on both axes: the combine step's upsampling (the renderer's linear
    /// sampler repeats in u, which would bleed glow from one side of the image to the other).
    upsampler: vk::Sampler,
    format: vk::Format,
}

impl GlowPass {
    /// The glow's pipelines, writing `format` (the HDR format); `upsampler` filters the
    /// coarser level linearly when it is added to the finer one.
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let (format, upsampler) = (setup.hdr_format, setup.samplers.linear_clamp);
        let pipeline = |name, shader, push_constant_bytes| {
            setup.pipeline(&PipelineDesc {
                push_constant_bytes,
                ..PipelineDesc::fullscreen(name, shader, &[format])
            })
        };
        let blur = pipeline(
            "glow_blur",
            "glow_blur.frag",
            std::mem::size_of::<BlurConstants>() as u32,
        )?;
        let combine = pipeline("glow_combine", "glow_combine.frag", 4)?;
        Ok(GlowPass {
            blur,
            combine,
            upsampler,
            format,
        })
    }

    /// Declares the glow of `hdr` (output size): returns a new image (or `into`, an
    /// output-sized image), `hdr` with its glow.
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        downsampler: &ResolvePass,
        hdr: &ImageHandle,
        settings: &GlowSettings,
        into: Option<ImageHandle>,
    ) -> ImageHandle {
        let settings = settings.clamped();
        let nearest = bindings.samplers.nearest;
        let blurred = self.levels(graph, bindings, downsampler, hdr, &settings);
        // Running mean, coarsest level first: after level k is folded in, `glow` holds the mean
        // of levels k..=L, so level k weighs 1 / (L - k + 1) against the coarser mean.
        let mut glow: Option<ImageHandle> = None;
        for (level, image) in (1..settings.levels + 1).zip(blurred).rev() {
            glow = Some(match glow {
                None => image,
                Some(coarser) => {
                    let folded = (settings.levels - level) as f32;
                    let inputs = [(&image, nearest), (&coarser, self.upsampler)];
                    let weight = folded / (folded + 1.0);
                    self.fullscreen(
                        graph,
                        &format!("glow_up_{level}"),
                        &self.combine,
                        &inputs,
                        level_scale(level),
                        weight,
                        None,
                    )
                }
            });
        }
        let glow = glow.expect("at least one level (clamped)");
        let inputs = [(hdr, nearest), (&glow, self.upsampler)];
        let strength = settings.strength;
        self.fullscreen(
            graph,
            "glow_composite",
            &self.combine,
            &inputs,
            1.0,
            strength,
            into,
        )
    }

    /// The glow's levels 1..=L of `hdr`: each the previous one box-filtered to half its size,
    /// then blurred vertically and horizontally (`settings` clamped). The debug views show
    /// them one by one.
    pub fn levels(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        downsampler: &ResolvePass,
        hdr: &ImageHandle,
        settings: &GlowSettings,
    ) -> Vec<ImageHandle> {
        let settings = settings.clamped();
        let nearest = bindings.samplers.nearest;
        let blur_constants = |direction| BlurConstants {
            direction,
            radius: (3.0 * settings.sigma).ceil() as i32,
            sigma: settings.sigma,
        };
        let mut blurred = Vec::new();
        let mut down: Option<ImageHandle> = None;
        for level in 1..=settings.levels {
            let scale = level_scale(level);
            let source = down.as_ref().unwrap_or(hdr);
            let next = downsampler.add_box_filter(
                graph,
                bindings,
                &format!("glow_down_{level}"),
                source,
                scale,
            );
            let inputs = [(&next, nearest)];
            let vertical = self.fullscreen(
                graph,
                &format!("glow_blur_v_{level}"),
                &self.blur,
                &inputs,
                scale,
                blur_constants([0, 1]),
                None,
            );
            let inputs = [(&vertical, nearest)];
            blurred.push(self.fullscreen(
                graph,
                &format!("glow_blur_h_{level}"),
                &self.blur,
                &inputs,
                scale,
                blur_constants([1, 0]),
                None,
            ));
            down = Some(next);
        }
        blurred
    }

    /// Declares pass `name`: `pipeline` draws a fullscreen triangle into a new image of `scale`
    /// times the output size (or into `into`, of that size), sampling `inputs` (binding i =
    /// inputs[i]) with `constants`.
    #[allow(clippy::too_many_arguments)]
    fn fullscreen<T: bytemuck::Pod>(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        name: &str,
        pipeline: &Pipeline,
        inputs: &[(&ImageHandle, vk::Sampler)],
        scale: f32,
        constants: T,
        into: Option<ImageHandle>,
    ) -> ImageHandle {
        let target = into.unwrap_or_else(|| {
            graph.create_image(
                name,
                ImageDesc {
                    format: self.format,
                    extent: ImageExtent::OutputRelative { scale },
                    layers: 1,
                    mip_levels: 1,
                },
            )
        });
        let mut pass = BoundPass::graphics(graph, name);
        for &(image, sampler) in inputs {
            pass.sample(image, sampler);
        }
        let target = pass.color(target, LoadOp::DontCare);
        pass.draw_fullscreen(*pipeline, constants);
        target
    }
}
