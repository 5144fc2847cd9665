//! What a pass callback records with: the command buffer and the plan's physical resources,
//! looked up by the ids the pass declared (and, in debug builds, only those).

use ash::vk;
use probelight_graph::{Plan, PlannedPass, ResourceId};

/// What a pass callback records with: the command buffer and the physical resources of the
/// plan, looked up by the ids the pass declared.
pub struct RecordCtx {
    pub device: ash::Device,
    pub push_descriptor: ash::khr::push_descriptor::Device,
    pub cmd: vk::CommandBuffer,
    pub(super) images: Vec<Option<BoundImage>>,
    pub(super) buffers: Vec<Option<vk::Buffer>>,
    /// Size of the current pass's attachments.
    pub render_extent: vk::Extent2D,
    /// While a pass's callback runs: what it declared, checked on every lookup.
    pub(super) declared: Option<Declared>,
}

/// The resources one pass declared, by id, and the names to complain with.
pub(super) struct Declared {
    pass: String,
    images: Vec<bool>,
    buffers: Vec<bool>,
    image_names: Vec<String>,
    buffer_names: Vec<String>,
}

impl Declared {
    /// Panics unless the pass declared resource `id` (an image or a buffer: `what`).
    fn check(&self, what: &str, declared: &[bool], names: &[String], id: ResourceId) {
        let i = id.0 as usize;
        assert!(
            declared.get(i).copied().unwrap_or(false),
            "pass '{}' looked up {what} '{}', which it did not declare",
            self.pass,
            names.get(i).map_or("<unknown>", String::as_str)
        );
    }

    pub(super) fn of(plan: &Plan, pass: &PlannedPass) -> Self {
        let mut images = vec![false; plan.images.len()];
        for used in &pass.image_uses {
            images[used.image.0 as usize] = true;
        }
        let mut buffers = vec![false; plan.buffers.len()];
        for id in pass.buffer_reads.iter().chain(&pass.buffer_writes) {
            buffers[id.0 as usize] = true;
        }
        Declared {
            pass: pass.name.clone(),
            images,
            buffers,
            image_names: plan.images.iter().map(|i| i.name.clone()).collect(),
            buffer_names: plan.buffers.iter().map(|b| b.name.clone()).collect(),
        }
    }
}

/// A plan image with its memory: its views and size.
#[derive(Clone, Copy, Debug)]
pub(super) struct BoundImage {
    pub(super) image: vk::Image,
    /// `TYPE_2D` for one layer, `TYPE_2D_ARRAY` for several.
    pub(super) view: vk::ImageView,
    /// Always `TYPE_2D_ARRAY`, for shaders that sample an array of any length (shadow maps).
    pub(super) array_view: vk::ImageView,
    pub(super) extent: vk::Extent2D,
}

impl RecordCtx {
    /// A pass may only look up what it declared (FrameGraph's `get` asserts the same): in
    /// debug builds a lookup of anything else panics, naming the pass and the resource.
    fn bound(&self, id: ResourceId) -> BoundImage {
        if let Some(d) = &self.declared {
            d.check("image", &d.images, &d.image_names, id);
        }
        self.images[id.0 as usize].expect("image declared by the pass")
    }
    pub fn view(&self, id: ResourceId) -> vk::ImageView {
        self.bound(id).view
    }
    pub fn array_view(&self, id: ResourceId) -> vk::ImageView {
        self.bound(id).array_view
    }
    pub fn image(&self, id: ResourceId) -> vk::Image {
        self.bound(id).image
    }
    pub fn image_extent(&self, id: ResourceId) -> vk::Extent2D {
        self.bound(id).extent
    }
    pub fn buffer(&self, id: ResourceId) -> vk::Buffer {
        if let Some(d) = &self.declared {
            d.check("buffer", &d.buffers, &d.buffer_names, id);
        }
        self.buffers[id.0 as usize].expect("buffer declared by the pass")
    }

    /// Sets a viewport and scissor covering the current render extent.
    pub fn set_full_viewport(&self) {
        let e = self.render_extent;
        unsafe {
            self.device.cmd_set_viewport(
                self.cmd,
                0,
                &[vk::Viewport {
                    x: 0.0,
                    y: 0.0,
                    width: e.width as f32,
                    height: e.height as f32,
                    min_depth: 0.0,
                    max_depth: 1.0,
                }],
            );
            self.device
                .cmd_set_scissor(self.cmd, 0, &[vk::Rect2D::default().extent(e)]);
        }
    }
}
