//! The last step of `compile()`: the phases' results put together as a [`Plan`].

use ash::vk;

use super::barriers::{Barriers, PassBarriers};
use super::pass_uses::{AttachmentUse, MergedBufferUse, MergedImageUse, PassUses};
use super::versions::VersionTable;
use super::{CompileOptions, Lifetimes};
use crate::builder::{Declarations, ResourceKey};
use crate::plan::{
    Attachment, CulledPass, ImageUse, MemoryReport, Plan, PlannedBuffer, PlannedImage, PlannedPass,
};
use crate::resource::{PassId, ResourceId};

pub(crate) struct PlanParts {
    pub versions: VersionTable,
    pub uses: Vec<PassUses>,
    pub live: Vec<bool>,
    pub schedule: Vec<usize>,
    pub lifetimes: Lifetimes,
    pub images: Vec<PlannedImage>,
    pub memory: MemoryReport,
    pub barriers: Barriers,
}

pub(crate) fn assemble_plan(
    declared: &Declarations,
    options: &CompileOptions,
    parts: PlanParts,
) -> Plan {
    let PlanParts {
        versions,
        uses,
        live,
        schedule,
        lifetimes,
        images,
        memory,
        barriers,
    } = parts;
    let passes = schedule
        .iter()
        .zip(barriers.passes)
        .map(|(&pass, barriers)| plan_pass(declared, &versions, &live, &uses, pass, barriers))
        .collect();
    let culled = (0..declared.passes.len())
        .filter(|&pass| !live[pass])
        .map(|pass| plan_culled(declared, &uses[pass], pass))
        .collect();
    let buffers = (0..declared.buffers.len())
        .map(|index| plan_buffer(declared, &schedule, &uses, &lifetimes, index))
        .collect();
    Plan {
        output_width: options.output_width,
        output_height: options.output_height,
        passes,
        culled,
        images,
        buffers,
        final_barriers: barriers.final_images,
        final_buffer_barriers: barriers.final_buffers,
        memory,
    }
}

fn plan_pass(
    declared: &Declarations,
    versions: &VersionTable,
    live: &[bool],
    uses: &[PassUses],
    pass: usize,
    barriers: PassBarriers,
) -> PlannedPass {
    let decl = &declared.passes[pass];
    let uses = &uses[pass];
    let edges = Edges::of(uses);
    let attachment = |a: &AttachmentUse| plan_attachment(declared, versions, live, a);
    let image_use = |u: &MergedImageUse| ImageUse {
        image: u.image,
        layout: u.sync.layout,
        stage: u.sync.stage,
        access: u.sync.access,
    };
    PlannedPass {
        id: PassId(pass as u32),
        name: decl.name.clone(),
        kind: decl.kind,
        image_barriers: barriers.images,
        buffer_barriers: barriers.buffers,
        color_attachments: uses.color_attachments.iter().map(attachment).collect(),
        depth_attachment: uses.depth_attachment.as_ref().map(attachment),
        render_extent: uses.render_extent,
        image_uses: uses.images.iter().map(image_use).collect(),
        reads: edges.reads,
        writes: edges.writes,
        buffer_reads: edges.buffer_reads,
        buffer_writes: edges.buffer_writes,
    }
}

fn plan_culled(declared: &Declarations, uses: &PassUses, pass: usize) -> CulledPass {
    let edges = Edges::of(uses);
    let image_names = edges
        .writes
        .iter()
        .map(|id| declared.name_of(ResourceKey::Image(*id)));
    let buffer_names = edges
        .buffer_writes
        .iter()
        .map(|id| declared.name_of(ResourceKey::Buffer(*id)));
    CulledPass {
        id: PassId(pass as u32),
        name: declared.passes[pass].name.clone(),
        unread_outputs: image_names.chain(buffer_names).map(str::to_owned).collect(),
        reads: edges.reads,
        writes: edges.writes,
        buffer_reads: edges.buffer_reads,
        buffer_writes: edges.buffer_writes,
    }
}

/// A buffer's usage flags are implied by the accesses of the live passes.
fn plan_buffer(
    declared: &Declarations,
    schedule: &[usize],
    uses: &[PassUses],
    lifetimes: &Lifetimes,
    index: usize,
) -> PlannedBuffer {
    let decl = &declared.buffers[index];
    let usage = schedule
        .iter()
        .flat_map(|&pass| &uses[pass].buffers)
        .filter(|u| u.buffer.0 as usize == index)
        .fold(vk::BufferUsageFlags::empty(), |flags, u| {
            flags | u.usage.usage_flags()
        });
    PlannedBuffer {
        id: ResourceId(index as u32),
        name: decl.name.clone(),
        size: decl.desc.size,
        usage,
        imported: decl.imported,
        lifetime: lifetimes.buffers[index],
    }
}

/// A pass's read and write edges, for DOT and debugging.
struct Edges {
    reads: Vec<ResourceId>,
    writes: Vec<ResourceId>,
    buffer_reads: Vec<ResourceId>,
    buffer_writes: Vec<ResourceId>,
}

impl Edges {
    fn of(uses: &PassUses) -> Self {
        let ids = |keep: fn(&MergedImageUse) -> bool| {
            uses.images
                .iter()
                .filter(|u| keep(u))
                .map(|u| u.image)
                .collect()
        };
        let buffer_ids = |keep: fn(&MergedBufferUse) -> bool| {
            uses.buffers
                .iter()
                .filter(|u| keep(u))
                .map(|u| u.buffer)
                .collect()
        };
        Self {
            reads: ids(|u| u.reads),
            writes: ids(|u| u.writes),
            buffer_reads: buffer_ids(|u| u.reads),
            buffer_writes: buffer_ids(|u| u.usage.writes),
        }
    }
}

/// Store the written contents when a live pass uses them later or the image outlives the
/// frame; a read-only attachment always keeps its contents (the recorder uses STORE_OP_NONE).
fn plan_attachment(
    declared: &Declarations,
    versions: &VersionTable,
    live: &[bool],
    attachment: &AttachmentUse,
) -> Attachment {
    let key = ResourceKey::Image(attachment.image);
    let store = attachment.read_only || declared.is_imported(key) || {
        let written = versions.of(key).get(attachment.version as usize + 1);
        let next = versions.of(key).get(attachment.version as usize + 2);
        let read_later = written.is_some_and(|v| v.readers.iter().any(|&r| live[r]));
        let built_on =
            next.is_some_and(|n| n.writer_keeps_previous && n.writer.is_some_and(|w| live[w]));
        read_later || built_on
    };
    let layout = if attachment.read_only {
        vk::ImageLayout::READ_ONLY_OPTIMAL
    } else {
        vk::ImageLayout::ATTACHMENT_OPTIMAL
    };
    Attachment {
        image: attachment.image,
        layout,
        load: attachment.load,
        store,
        read_only: attachment.read_only,
    }
}
