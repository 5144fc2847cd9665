//! The result of `compile()`: plain data the recorder walks, plus the pass callbacks.
//!
//! Vulkan flags, layouts and formats serialise as their Debug names ("COLOR_ATTACHMENT_OUTPUT",
//! "A | B", "NONE" for no bits). Images and buffers have separate id spaces:
//! `images[id.0].id == id` and `buffers[id.0].id == id`.

use std::fmt::Debug;

use ash::vk;
use serde::{Serialize, Serializer};

use crate::builder::{Callback, LoadOp, PassKind};
use crate::resource::{PassId, ResourceId};

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    pub output_width: u32,
    pub output_height: u32,
    /// Execution order; culled passes are not here.
    pub passes: Vec<PlannedPass>,
    pub culled: Vec<CulledPass>,
    /// Every declared image, index = `ResourceId.0`.
    pub images: Vec<PlannedImage>,
    /// Every declared buffer, index = `ResourceId.0`.
    pub buffers: Vec<PlannedBuffer>,
    /// Imported images to their final state, after the last pass.
    pub final_barriers: Vec<ImageBarrier>,
    /// Imported buffers whose last use wrote, made visible to host reads (readback).
    pub final_buffer_barriers: Vec<BufferBarrier>,
    pub memory: MemoryReport,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedPass {
    pub id: PassId,
    pub name: String,
    pub kind: PassKind,
    /// Recorded before the pass (one vkCmdPipelineBarrier2).
    pub image_barriers: Vec<ImageBarrier>,
    pub buffer_barriers: Vec<BufferBarrier>,
    /// In declaration order.
    pub color_attachments: Vec<Attachment>,
    pub depth_attachment: Option<Attachment>,
    /// The attachments' common size; `None` without attachments.
    pub render_extent: Option<(u32, u32)>,
    /// Every image the pass touches and its layout during the pass (for descriptors).
    pub image_uses: Vec<ImageUse>,
    /// Images whose previous contents the pass uses.
    pub reads: Vec<ResourceId>,
    pub writes: Vec<ResourceId>,
    pub buffer_reads: Vec<ResourceId>,
    pub buffer_writes: Vec<ResourceId>,
}

/// A pass removed because nothing that reaches a sink uses its outputs. Its declared edges
/// are kept so DOT can draw them greyed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CulledPass {
    pub id: PassId,
    pub name: String,
    /// Names of the resources it writes that no live pass reads.
    pub unread_outputs: Vec<String>,
    pub reads: Vec<ResourceId>,
    pub writes: Vec<ResourceId>,
    pub buffer_reads: Vec<ResourceId>,
    pub buffer_writes: Vec<ResourceId>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Attachment {
    pub image: ResourceId,
    #[serde(serialize_with = "vk_name")]
    pub layout: vk::ImageLayout,
    pub load: LoadOp,
    /// The contents must survive the pass. For a read-only attachment always true: use
    /// STORE_OP_NONE, which keeps them without a write.
    pub store: bool,
    pub read_only: bool,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ImageBarrier {
    pub image: ResourceId,
    #[serde(serialize_with = "vk_name")]
    pub src_stage: vk::PipelineStageFlags2,
    #[serde(serialize_with = "vk_name")]
    pub src_access: vk::AccessFlags2,
    #[serde(serialize_with = "vk_name")]
    pub dst_stage: vk::PipelineStageFlags2,
    #[serde(serialize_with = "vk_name")]
    pub dst_access: vk::AccessFlags2,
    #[serde(serialize_with = "vk_name")]
    pub old_layout: vk::ImageLayout,
    #[serde(serialize_with = "vk_name")]
    pub new_layout: vk::ImageLayout,
    #[serde(serialize_with = "vk_name")]
    pub aspect: vk::ImageAspectFlags,
    /// Set on the first use of memory another transient used before (that one; the source
    /// scope covers every earlier occupant of these bytes).
    pub aliased_from: Option<ResourceId>,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
pub struct BufferBarrier {
    pub buffer: ResourceId,
    #[serde(serialize_with = "vk_name")]
    pub src_stage: vk::PipelineStageFlags2,
    #[serde(serialize_with = "vk_name")]
    pub src_access: vk::AccessFlags2,
    #[serde(serialize_with = "vk_name")]
    pub dst_stage: vk::PipelineStageFlags2,
    #[serde(serialize_with = "vk_name")]
    pub dst_access: vk::AccessFlags2,
}

/// One image as one pass uses it (all its usages in the pass merged).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ImageUse {
    pub image: ResourceId,
    #[serde(serialize_with = "vk_name")]
    pub layout: vk::ImageLayout,
    #[serde(serialize_with = "vk_name")]
    pub stage: vk::PipelineStageFlags2,
    #[serde(serialize_with = "vk_name")]
    pub access: vk::AccessFlags2,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedImage {
    pub id: ResourceId,
    pub name: String,
    #[serde(serialize_with = "vk_name")]
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    pub layers: u32,
    pub mip_levels: u32,
    /// The union of all live uses: create the image with it.
    #[serde(serialize_with = "vk_name")]
    pub usage: vk::ImageUsageFlags,
    pub imported: bool,
    /// First and last schedule position using it; `None`: no live pass does (do not create it).
    pub lifetime: Option<(usize, usize)>,
    /// Transients with a lifetime: where they live in the shared allocation.
    pub alias: Option<AliasSlot>,
    /// The transient that used these bytes last before this one (debug poisoning).
    pub previous_occupant: Option<ResourceId>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedBuffer {
    pub id: ResourceId,
    pub name: String,
    pub size: u64,
    /// Implied by the declared accesses.
    #[serde(serialize_with = "vk_name")]
    pub usage: vk::BufferUsageFlags,
    pub imported: bool,
    pub lifetime: Option<(usize, usize)>,
}

/// A transient image's place in the one allocation all transients share.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
pub struct AliasSlot {
    pub offset: u64,
    pub size: u64,
}

/// Transient image memory (buffers are not aliased and not counted).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct MemoryReport {
    /// Whether this plan's slots share memory.
    pub aliasing: bool,
    /// Allocation size with aliasing.
    pub aliased_bytes: u64,
    /// Allocation size without aliasing: every transient in its own aligned range.
    pub unaliased_bytes: u64,
    /// The size of the allocation this plan's slots need (one of the two above).
    pub heap_bytes: u64,
    /// The largest alignment among the transients: allocate with at least this.
    pub heap_alignment: u64,
    pub transient_images: usize,
}

/// The plan and the callbacks that record its passes.
pub struct CompiledGraph<C> {
    pub plan: Plan,
    /// Indexed by `PassId.0`.
    callbacks: Vec<Option<Callback<C>>>,
}

impl<C> CompiledGraph<C> {
    /// Culled passes lose their callbacks: they must never record.
    pub(crate) fn new(plan: Plan, mut callbacks: Vec<Option<Callback<C>>>) -> Self {
        for culled in &plan.culled {
            if let Some(callback) = callbacks.get_mut(culled.id.0 as usize) {
                *callback = None;
            }
        }
        Self { plan, callbacks }
    }

    /// Runs the callback of one planned pass (no-op for a pass without one, or culled).
    pub fn record_pass(&mut self, pass: PassId, ctx: &mut C) {
        if let Some(Some(record)) = self.callbacks.get_mut(pass.0 as usize) {
            record(ctx);
        }
    }
}

impl<C> Debug for CompiledGraph<C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CompiledGraph")
            .field("plan", &self.plan)
            .finish_non_exhaustive()
    }
}

/// A Vulkan value by its Debug name; no bits at all is "NONE".
pub(crate) fn vk_text<T: Debug>(value: &T) -> String {
    match format!("{value:?}") {
        text if text.is_empty() => "NONE".to_owned(),
        text => text,
    }
}

fn vk_name<T: Debug, S: Serializer>(value: &T, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(&vk_text(value))
}
