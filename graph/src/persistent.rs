//! Results kept across frames: an image that outlives the frame, with the key of the inputs
//! its contents were made from.
//!
//! A frame imports a [`Persistent`] image with the key of this frame's inputs (say, the lights'
//! generation and the shadow settings). If the key is the one the contents were made from, the
//! import is [`Import::Kept`]: the image comes in readable, and the frame declares no pass to
//! fill it (its readers read the kept contents). Otherwise it is [`Import::Stale`]: the image
//! comes in undefined and the frame declares the passes that fill it; once that frame has run,
//! [`Persistent::filled`] records the key. The graph itself needs nothing new: an imported
//! image's initial version is readable, and its final version is a sink, so the passes that
//! refill a stale image are never culled.

use crate::builder::RenderGraph;
use crate::resource::{ImageDesc, ImageHandle, ImageState};

/// A persistent image's description and the key of the inputs its contents were made from.
#[derive(Clone, Debug)]
pub struct Persistent<K> {
    name: String,
    desc: ImageDesc,
    /// The state the image is left in at the end of every frame, and found in by the next.
    state: ImageState,
    key: Option<K>,
    /// Key of the frame declared last, recorded by `filled` once that frame ran.
    pending: Option<K>,
}

/// How a frame imported a persistent image.
#[derive(Debug)]
pub enum Import {
    /// The contents are valid for this frame's key: read them, write nothing.
    Kept(ImageHandle),
    /// The contents are not: declare the passes that fill the image (from nothing).
    Stale(ImageHandle),
}

impl Import {
    /// The imported image's handle, kept or stale.
    pub fn handle(&self) -> &ImageHandle {
        match self {
            Import::Kept(h) | Import::Stale(h) => h,
        }
    }
}

impl<K: PartialEq + Clone> Persistent<K> {
    /// An image `desc` that every frame leaves in `state` (where its readers want it).
    pub fn new(name: &str, desc: ImageDesc, state: ImageState) -> Self {
        Persistent {
            name: name.to_owned(),
            desc,
            state,
            key: None,
            pending: None,
        }
    }

    /// What the image is (format and size), as every frame imports it.
    pub fn desc(&self) -> &ImageDesc {
        &self.desc
    }

    /// Whether the contents were made from `key`.
    pub fn is_valid_for(&self, key: &K) -> bool {
        self.key.as_ref() == Some(key)
    }

    /// Imports the image into `graph` for a frame whose inputs have `key`.
    pub fn import<C>(&mut self, graph: &mut RenderGraph<C>, key: &K) -> Import {
        if self.is_valid_for(key) {
            self.pending = None;
            Import::Kept(graph.import_image(&self.name, self.desc, self.state, self.state))
        } else {
            // Until the frame that refills it has run, the contents are valid for nothing.
            self.key = None;
            self.pending = Some(key.clone());
            // The contents are discarded, but the refill must still wait for the last frame's
            // readers (an earlier submission may be in flight): write-after-read.
            let discarded = ImageState {
                stage: self.state.stage,
                ..ImageState::UNDEFINED
            };
            Import::Stale(graph.import_image(&self.name, self.desc, discarded, self.state))
        }
    }

    /// Imports the image only if its contents were made from `key` (a frame that merely shows
    /// them); otherwise declares nothing and returns `None`.
    pub fn import_kept<C>(&mut self, graph: &mut RenderGraph<C>, key: &K) -> Option<ImageHandle> {
        self.is_valid_for(key)
            .then(|| graph.import_image(&self.name, self.desc, self.state, self.state))
    }

    /// The frame declared last has run: a stale image it refilled is now valid for its key.
    pub fn filled(&mut self) {
        if let Some(key) = self.pending.take() {
            self.key = Some(key);
        }
    }

    /// The frame declared last has run and left contents made from `key` (a pass that updates
    /// a kept image in place, such as a running mean, names the key of what it made).
    pub fn made_from(&mut self, key: K) {
        self.pending = None;
        self.key = Some(key);
    }

    /// Forget the contents (the image's memory was replaced, or a frame failed).
    pub fn invalidate(&mut self) {
        self.key = None;
        self.pending = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builder::{ClearValue, LoadOp, PassKind};
    use crate::compile::CompileOptions;
    use ash::vk;

    fn sampled() -> ImageState {
        ImageState {
            layout: vk::ImageLayout::READ_ONLY_OPTIMAL,
            stage: vk::PipelineStageFlags2::FRAGMENT_SHADER,
            access: vk::AccessFlags2::SHADER_SAMPLED_READ,
        }
    }

    /// A frame: the persistent map (filled by `bake` when stale), read by `shade`.
    fn frame(cache: &mut Persistent<u32>, key: u32) -> Vec<String> {
        let mut graph = RenderGraph::<()>::new();
        let map = match cache.import(&mut graph, &key) {
            Import::Kept(h) => h,
            Import::Stale(h) => {
                let mut bake = graph.add_pass("bake", PassKind::Graphics);
                let h = bake.write_depth(h, LoadOp::Clear(ClearValue::Depth(1.0)));
                drop(bake);
                h
            }
        };
        let out = graph.import_image(
            "out",
            ImageDesc::absolute(vk::Format::R8G8B8A8_UNORM, 4, 4),
            ImageState::UNDEFINED,
            sampled(),
        );
        let mut shade = graph.add_pass("shade", PassKind::Graphics);
        shade.read_sampled(&map, vk::PipelineStageFlags2::FRAGMENT_SHADER);
        shade.write_color(out, LoadOp::DontCare);
        drop(shade);
        let plan = graph
            .compile(&CompileOptions::new(4, 4))
            .expect("valid frame")
            .plan;
        plan.passes.iter().map(|p| p.name.clone()).collect()
    }

    #[test]
    fn a_kept_image_is_not_refilled_until_its_key_changes() {
        let desc = ImageDesc::absolute(vk::Format::D16_UNORM, 8, 8);
        let mut cache = Persistent::new("shadow_maps", desc, sampled());
        assert_eq!(frame(&mut cache, 1), ["bake", "shade"]);
        cache.filled();
        assert_eq!(frame(&mut cache, 1), ["shade"], "same inputs: kept");
        cache.filled();
        assert_eq!(frame(&mut cache, 1), ["shade"]);
        assert_eq!(
            frame(&mut cache, 2),
            ["bake", "shade"],
            "new inputs: refilled"
        );
        // The refill did not run (no `filled`): still stale, for either key.
        assert_eq!(frame(&mut cache, 1), ["bake", "shade"]);
        cache.filled();
        assert!(cache.is_valid_for(&1) && !cache.is_valid_for(&2));
        let mut graph = RenderGraph::<()>::new();
        assert!(cache.import_kept(&mut graph, &1).is_some());
        assert!(cache.import_kept(&mut graph, &2).is_none());
        cache.invalidate();
        assert_eq!(frame(&mut cache, 1), ["bake", "shade"]);
    }

    /// A refill discards the old contents (from UNDEFINED) but still waits for the readers of
    /// the last frame, which may be in flight in an earlier submission: write-after-read.
    #[test]
    fn a_refill_waits_for_the_last_frames_readers() {
        let desc = ImageDesc::absolute(vk::Format::D16_UNORM, 8, 8);
        let mut cache = Persistent::new("shadow_maps", desc, sampled());
        let mut graph = RenderGraph::<()>::new();
        let Import::Stale(map) = cache.import(&mut graph, &1) else {
            panic!("a new image is stale");
        };
        let mut bake = graph.add_pass("bake", PassKind::Graphics);
        bake.write_depth(map, LoadOp::Clear(ClearValue::Depth(1.0)));
        drop(bake);
        let plan = graph
            .compile(&CompileOptions::new(4, 4))
            .expect("valid frame")
            .plan;
        let barrier = &plan.passes[0].image_barriers[0];
        assert_eq!(barrier.old_layout, vk::ImageLayout::UNDEFINED);
        assert_eq!(barrier.src_stage, vk::PipelineStageFlags2::FRAGMENT_SHADER);
        assert_eq!(barrier.src_access, vk::AccessFlags2::NONE);
    }
}
