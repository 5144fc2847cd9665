//! Progressive refinement of a still image: each frame's HDR image blended into a running mean
//! that outlives the frame (an RGBA32F [`Persistent`] image), which every later pass (glow,
//! tone mapping, readback) reads instead of the frame's own image. A change of camera, scene or
//! settings starts a new mean (a new epoch: the image is stale, the first frame clears it).
//! What differs between the accumulated frames (sub-pixel jitter, light sets) is
//! `crate::accumulate`'s.

use anyhow::Result;
use ash::vk;
use probelight_graph::{
    ClearValue, ImageDesc, ImageHandle, ImageState, Import, LoadOp, Persistent, RenderGraph,
};

use super::bound::BoundPass;
use super::glow::GlowSettings;
use super::FrameBindings;
use super::PassSetup;
use crate::vk::pipeline::{draw_fullscreen, Blend, Pipeline, PipelineDesc};
use crate::vk::{Context, Image, RecordCtx};

/// The running mean's format: fp32, so that 1/k of a frame still counts after many frames.
pub const MEAN_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

#[derive(Clone, Copy)]
pub struct AccumulatePass {
    pipeline: Pipeline,
}

impl AccumulatePass {
    pub fn new(setup: &PassSetup) -> Result<Self> {
        let pipeline = setup.pipeline(&PipelineDesc {
            blend: Blend::RunningMean,
            ..PipelineDesc::fullscreen("accumulate", "accumulate.frag", &[MEAN_FORMAT])
        })?;
        Ok(AccumulatePass { pipeline })
    }

    /// Declares the pass that blends `hdr` (output size) into `mean`'s running mean as its
    /// frame number `mean.frames`; returns the mean's new version and the id to import its
    /// image under.
    pub fn add(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        bindings: &FrameBindings,
        hdr: &ImageHandle,
        mean: &mut RunningMean,
    ) -> (ImageHandle, probelight_graph::ResourceId) {
        let import = mean.history.import(graph, &(mean.epoch, mean.frames));
        let id = import.handle().id();
        let (target, load) = match import {
            Import::Kept(h) => (h, LoadOp::Load),
            // Not the mean of `frames` frames of this epoch (new, resized, or a frame failed):
            // this frame starts it, from a cleared image (w = 1 ignores it, but 0 * NaN would
            // not).
            Import::Stale(h) => {
                mean.frames = 0;
                (h, LoadOp::Clear(ClearValue::Color([0.0; 4])))
            }
        };
        let weight = 1.0 / (mean.frames as f32 + 1.0);
        let mut pass = BoundPass::graphics(graph, "accumulate");
        pass.sample(hdr, bindings.samplers.nearest);
        let target = pass.color(target, load);
        let pipeline = self.pipeline;
        pass.record(move |rec, descriptors| {
            unsafe {
                rec.device
                    .cmd_set_blend_constants(rec.cmd, &[0.0, 0.0, 0.0, weight])
            };
            draw_fullscreen::<()>(rec, &pipeline, descriptors, None);
        });
        (target, id)
    }
}

/// The post-processing a finished mean is shown with before tone mapping: what the kept
/// post-processed image ([`RunningMean::import_shown`]) was made under, besides the mean.
#[derive(Clone, Debug, PartialEq)]
pub struct PostProcessing {
    pub glow: Option<GlowSettings>,
    pub vignette: Option<f32>,
}

impl PostProcessing {
    /// Whether any pass runs between the mean and tone mapping.
    pub fn any(&self) -> bool {
        self.glow.is_some() || self.vignette.is_some()
    }
}

/// The running mean of a still view's frames, across frames.
pub struct RunningMean {
    /// Keyed by (epoch, frames in it): each frame's pass turns the mean of k frames into the
    /// mean of k + 1.
    history: Persistent<(u64, u32)>,
    image: Image,
    /// The finished mean after its post-processing (glow, vignette), as tone mapping reads
    /// it, keyed by (epoch, frames, post-processing): a frame that changes only the exposure
    /// then runs tone mapping alone. The frame that finishes the mean (or the first to show it
    /// under new post-processing) renders its last post-processing pass into it.
    shown_history: Persistent<(u64, u32, PostProcessing)>,
    shown: Image,
    /// Changes whenever the mean starts over.
    pub epoch: u64,
    /// How many frames the mean holds.
    pub frames: u32,
    /// The mean is finished at this many frames: later frames only show it.
    pub limit: u32,
    width: u32,
    height: u32,
}

impl RunningMean {
    /// An empty mean of at most `limit` frames for images of `width` x `height`, shown
    /// post-processed in `hdr_format` (the renderer's).
    pub fn new(
        ctx: &Context,
        width: u32,
        height: u32,
        limit: u32,
        hdr_format: vk::Format,
    ) -> Result<Self> {
        let extent = vk::Extent2D { width, height };
        let mut shown = Image::new(
            ctx,
            "shown",
            hdr_format,
            extent,
            1,
            // Read back as `render --accumulate`'s EXR.
            vk::ImageUsageFlags::COLOR_ATTACHMENT
                | vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::TRANSFER_SRC,
        )?;
        let image = Image::new(
            ctx,
            "accumulated",
            MEAN_FORMAT,
            extent,
            1,
            // Read back by the window's screenshot key.
            vk::ImageUsageFlags::COLOR_ATTACHMENT
                | vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::TRANSFER_SRC,
        );
        let image = match image {
            Ok(image) => image,
            Err(e) => {
                shown.destroy(ctx);
                return Err(e);
            }
        };
        let sampled = ImageState {
            layout: vk::ImageLayout::READ_ONLY_OPTIMAL,
            stage: vk::PipelineStageFlags2::FRAGMENT_SHADER,
            access: vk::AccessFlags2::SHADER_SAMPLED_READ,
        };
        Ok(RunningMean {
            history: Persistent::new(
                "accumulated",
                ImageDesc::absolute(MEAN_FORMAT, width, height),
                sampled,
            ),
            image,
            shown_history: Persistent::new(
                "shown",
                ImageDesc::absolute(hdr_format, width, height),
                sampled,
            ),
            shown,
            epoch: 0,
            frames: 0,
            limit,
            width,
            height,
        })
    }

    /// Whether it holds images of `width` x `height`.
    pub fn fits(&self, width: u32, height: u32) -> bool {
        (self.width, self.height) == (width, height)
    }

    /// Starts a new mean (the camera, the scene or a setting changed).
    pub fn restart(&mut self) {
        self.epoch += 1;
        self.frames = 0;
        self.history.invalidate();
        self.shown_history.invalidate();
    }

    /// Whether the mean holds all the frames it will take.
    pub fn is_finished(&self) -> bool {
        self.frames >= self.limit
    }

    /// A finished mean, imported as it is for a frame that only post-processes and shows it;
    /// `None` while it is still refining (or its contents are gone).
    pub fn import_finished<C>(
        &mut self,
        graph: &mut RenderGraph<C>,
    ) -> Option<(ImageHandle, probelight_graph::ResourceId)> {
        if !self.is_finished() {
            return None;
        }
        let mean = self
            .history
            .import_kept(graph, &(self.epoch, self.frames))?;
        let id = mean.id();
        Some((mean, id))
    }

    /// The finished mean as `post` made it, imported for a frame that changes only what
    /// comes after the post-processing (tone mapping); `None` where the kept image is of
    /// another mean or other post-processing.
    pub fn import_shown<C>(
        &mut self,
        graph: &mut RenderGraph<C>,
        post: &PostProcessing,
    ) -> Option<ImageHandle> {
        let key = (self.epoch, self.frames, post.clone());
        self.shown_history.import_kept(graph, &key)
    }

    /// The image that this frame's last post-processing pass renders into, where the mean
    /// is finished once the frame has run (`accumulates`: whether the frame adds an image to
    /// it); `None` while it is still refining.
    pub fn shown_target<C>(
        &mut self,
        graph: &mut RenderGraph<C>,
        post: &PostProcessing,
        accumulates: bool,
    ) -> Option<ImageHandle> {
        let frames = self.frames + accumulates as u32;
        if frames < self.limit {
            return None;
        }
        let key = (self.epoch, frames, post.clone());
        Some(self.shown_history.import(graph, &key).handle().clone())
    }

    /// The frame declared last ran: its image is in the mean (a frame that only showed a
    /// finished mean changed nothing), and a post-processed mean it rendered is kept.
    pub fn frame_done(&mut self) {
        if !self.is_finished() {
            self.frames += 1;
            self.history.made_from((self.epoch, self.frames));
        }
        self.shown_history.filled();
    }

    /// The frame declared last failed: the mean starts over.
    pub fn frame_failed(&mut self) {
        self.restart();
    }

    /// The image and its view, for `Imports`.
    pub fn image(&self) -> (vk::Image, vk::ImageView) {
        (self.image.image, self.image.view)
    }

    /// The post-processed mean's image and view, for `Imports`.
    pub fn shown_image(&self) -> (vk::Image, vk::ImageView) {
        (self.shown.image, self.shown.view)
    }

    pub fn destroy(&mut self, ctx: &Context) {
        self.image.destroy(ctx);
        self.shown.destroy(ctx);
    }
}
