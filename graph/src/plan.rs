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

/// A compiled frame as plain data: the passes in execution order with the barriers before
/// each, and every resource's size, usage, lifetime and memory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    /// Width of the output the plan was compiled for.
    pub output_width: u32,
    /// Height of the output the plan was compiled for.
    pub output_height: u32,
    /// Execution order; culled passes are not here.
    pub passes: Vec<PlannedPass>,
    /// The passes removed because no sink uses their outputs, in declaration order.
    pub culled: Vec<CulledPass>,
    /// Every declared image, index = `ResourceId.0`.
    pub images: Vec<PlannedImage>,
    /// Every declared buffer, index = `ResourceId.0`.
    pub buffers: Vec<PlannedBuffer>,
    /// Imported images to their final state, after the last pass.
    pub final_barriers: Vec<ImageBarrier>,
    /// Imported buffers whose last use wrote, made visible to host reads (readback).
    pub final_buffer_barriers: Vec<BufferBarrier>,
    /// How the transient images share memory, and how much they need.
    pub memory: MemoryReport,
}

/// One pass of the schedule: the barriers to record before it, its attachments, and what it
/// touches.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedPass {
    /// The pass's declaration number; hand it to [`CompiledGraph::record_pass`].
    pub id: PassId,
    /// The name given to `add_pass`.
    pub name: String,
    /// The queue capabilities it needs.
    pub kind: PassKind,
    /// Recorded before the pass (one vkCmdPipelineBarrier2).
    pub image_barriers: Vec<ImageBarrier>,
    /// Recorded before the pass, in the same call as the image barriers.
    pub buffer_barriers: Vec<BufferBarrier>,
    /// In declaration order.
    pub color_attachments: Vec<Attachment>,
    /// The depth attachment, written or read-only, if any.
    pub depth_attachment: Option<Attachment>,
    /// The attachments' common size; `None` without attachments.
    pub render_extent: Option<(u32, u32)>,
    /// Every image the pass touches and its layout during the pass (for descriptors).
    pub image_uses: Vec<ImageUse>,
    /// Images whose previous contents the pass uses.
    pub reads: Vec<ResourceId>,
    /// Images the pass writes (each gets a new version).
    pub writes: Vec<ResourceId>,
    /// Buffers the pass reads (`read_buffer`).
    pub buffer_reads: Vec<ResourceId>,
    /// Buffers the pass writes (`write_buffer`).
    pub buffer_writes: Vec<ResourceId>,
}

/// A pass removed because nothing that reaches a sink uses its outputs. Its declared edges
/// are kept so DOT can draw them greyed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CulledPass {
    /// The pass's declaration number; its callback is dropped.
    pub id: PassId,
    /// The name given to `add_pass`.
    pub name: String,
    /// Names of the resources it writes that no live pass reads.
    pub unread_outputs: Vec<String>,
    /// Images whose previous contents it would have used.
    pub reads: Vec<ResourceId>,
    /// Images it would have written.
    pub writes: Vec<ResourceId>,
    /// Buffers it would have read.
    pub buffer_reads: Vec<ResourceId>,
    /// Buffers it would have written.
    pub buffer_writes: Vec<ResourceId>,
}

/// An image bound as a colour or depth attachment, and how rendering begins and ends on it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Attachment {
    /// The image bound.
    pub image: ResourceId,
    /// Its layout during the pass: ATTACHMENT_OPTIMAL, or READ_ONLY_OPTIMAL when read-only.
    #[serde(serialize_with = "vk_name")]
    pub layout: vk::ImageLayout,
    /// What the attachment starts from; a read-only attachment always loads.
    pub load: LoadOp,
    /// The contents must survive the pass. For a read-only attachment always true: use
    /// STORE_OP_NONE, which keeps them without a write.
    pub store: bool,
    /// Depth test without depth writes (`read_depth`).
    pub read_only: bool,
}

/// One synchronization2 image barrier, possibly with a layout transition, over the whole
/// image (every layer and mip level).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ImageBarrier {
    /// The image it synchronises.
    pub image: ResourceId,
    /// The stages of the earlier uses, which must finish first.
    #[serde(serialize_with = "vk_name")]
    pub src_stage: vk::PipelineStageFlags2,
    /// The earlier writes to make available (none after reads alone).
    #[serde(serialize_with = "vk_name")]
    pub src_access: vk::AccessFlags2,
    /// The stages of the next uses, which wait.
    #[serde(serialize_with = "vk_name")]
    pub dst_stage: vk::PipelineStageFlags2,
    /// The accesses of the next uses, which the writes are made visible to.
    #[serde(serialize_with = "vk_name")]
    pub dst_access: vk::AccessFlags2,
    /// The layout before; UNDEFINED discards the contents.
    #[serde(serialize_with = "vk_name")]
    pub old_layout: vk::ImageLayout,
    /// The layout after.
    #[serde(serialize_with = "vk_name")]
    pub new_layout: vk::ImageLayout,
    /// The aspects of the image's format (see `format_aspect`).
    #[serde(serialize_with = "vk_name")]
    pub aspect: vk::ImageAspectFlags,
    /// Set on the first use of memory another transient used before (that one; the source
    /// scope covers every earlier occupant of these bytes).
    pub aliased_from: Option<ResourceId>,
}

/// One synchronization2 buffer barrier over the whole buffer.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
pub struct BufferBarrier {
    /// The buffer it synchronises.
    pub buffer: ResourceId,
    /// The stages of the earlier uses, which must finish first.
    #[serde(serialize_with = "vk_name")]
    pub src_stage: vk::PipelineStageFlags2,
    /// The earlier writes to make available (none after reads alone).
    #[serde(serialize_with = "vk_name")]
    pub src_access: vk::AccessFlags2,
    /// The stages of the next uses, which wait (HOST for a readback).
    #[serde(serialize_with = "vk_name")]
    pub dst_stage: vk::PipelineStageFlags2,
    /// The accesses of the next uses, which the writes are made visible to.
    #[serde(serialize_with = "vk_name")]
    pub dst_access: vk::AccessFlags2,
}

/// One image as one pass uses it (all its usages in the pass merged).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ImageUse {
    /// The image used.
    pub image: ResourceId,
    /// Its one layout throughout the pass (the layout its descriptors name).
    #[serde(serialize_with = "vk_name")]
    pub layout: vk::ImageLayout,
    /// The stages that use it.
    #[serde(serialize_with = "vk_name")]
    pub stage: vk::PipelineStageFlags2,
    /// The accesses of those stages.
    #[serde(serialize_with = "vk_name")]
    pub access: vk::AccessFlags2,
}

/// A declared image as the plan needs it: its resolved size, the usage to create it with, its
/// lifetime and, for a transient, its place in memory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedImage {
    /// Its id, which is its index in [`Plan::images`].
    pub id: ResourceId,
    /// The name it was declared with.
    pub name: String,
    /// The format it was declared with.
    #[serde(serialize_with = "vk_name")]
    pub format: vk::Format,
    /// Width in texels, resolved for the output.
    pub width: u32,
    /// Height in texels, resolved for the output.
    pub height: u32,
    /// Array layers.
    pub layers: u32,
    /// Mip levels.
    pub mip_levels: u32,
    /// The union of all live uses: create the image with it.
    #[serde(serialize_with = "vk_name")]
    pub usage: vk::ImageUsageFlags,
    /// Declared with `import_image`: the caller owns the image; the graph only synchronises it.
    pub imported: bool,
    /// First and last schedule position using it; `None`: no live pass does (do not create it).
    pub lifetime: Option<(usize, usize)>,
    /// Transients with a lifetime: where they live in the shared allocation.
    pub alias: Option<AliasSlot>,
    /// The transient that used these bytes last before this one (debug poisoning).
    pub previous_occupant: Option<ResourceId>,
}

/// A declared buffer as the plan needs it: its size, the usage to create it with and its
/// lifetime.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedBuffer {
    /// Its id, which is its index in [`Plan::buffers`].
    pub id: ResourceId,
    /// The name it was declared with.
    pub name: String,
    /// Size in bytes.
    pub size: u64,
    /// Implied by the declared accesses.
    #[serde(serialize_with = "vk_name")]
    pub usage: vk::BufferUsageFlags,
    /// Declared with `import_buffer`: the caller owns the buffer; the graph only synchronises it.
    pub imported: bool,
    /// First and last schedule position using it; `None`: no live pass does.
    pub lifetime: Option<(usize, usize)>,
}

/// A transient image's place in the one allocation all transients share.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
pub struct AliasSlot {
    /// Where the image starts, in bytes from the start of the allocation (aligned for it).
    pub offset: u64,
    /// How many bytes it occupies from there.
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
    /// How many transient images were placed (those that some live pass uses).
    pub transient_images: usize,
}

/// The plan and the callbacks that record its passes.
pub struct CompiledGraph<C> {
    /// What to record, and in which order.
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
