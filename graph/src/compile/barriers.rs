//! Phase 10 of `compile()`: synchronization2 barriers and layout transitions.
//!
//! Each resource's uses in schedule order are cut into *groups*: a single write, or a run of
//! reads in one layout. One barrier goes before each group, and none inside it, so two reads
//! in the same layout never get a barrier between them; the barrier before the first read
//! covers the stages of all of them. A barrier is needed when the layout changes, after a
//! write (read- and write-after-write: a memory barrier), or before a write that follows
//! reads (write-after-read: an execution dependency, no access to make available).

use ash::vk;

use super::alias::Occupancy;
use super::PassUses;
use crate::builder::Declarations;
use crate::plan::{BufferBarrier, ImageBarrier, PlannedImage};
use crate::resource::{ImageState, ResourceId};
use crate::usage::{format_aspect, write_bits};

/// What follows a use must wait for: its stages and, if it wrote, its writes.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
struct Scope {
    stage: vk::PipelineStageFlags2,
    /// Write bits only: reads need not be made available.
    access: vk::AccessFlags2,
    writes: bool,
}

impl Scope {
    const NOTHING: Scope = Scope {
        stage: vk::PipelineStageFlags2::NONE,
        access: vk::AccessFlags2::NONE,
        writes: false,
    };

    fn union(self, other: Scope) -> Scope {
        Scope {
            stage: self.stage | other.stage,
            access: self.access | other.access,
            writes: self.writes || other.writes,
        }
    }
}

/// A resource's state between groups.
#[derive(Copy, Clone, Debug)]
struct Track {
    layout: vk::ImageLayout,
    scope: Scope,
}

impl Track {
    fn from_state(state: &ImageState) -> Track {
        let access = write_bits(state.access);
        let scope = Scope {
            stage: state.stage,
            access,
            writes: !access.is_empty(),
        };
        Track {
            layout: state.layout,
            scope,
        }
    }
}

/// One write, or reads in one layout, at schedule positions starting from `first`.
/// Buffers have no layout: `UNDEFINED` stands in, so one grouping rule serves both.
#[derive(Copy, Clone, Debug)]
struct Group {
    first: usize,
    layout: vk::ImageLayout,
    stage: vk::PipelineStageFlags2,
    access: vk::AccessFlags2,
    writes: bool,
}

impl Group {
    fn track_after(&self) -> Track {
        let scope = if self.writes {
            Scope {
                stage: self.stage,
                access: write_bits(self.access),
                writes: true,
            }
        } else {
            Scope {
                stage: self.stage,
                access: vk::AccessFlags2::NONE,
                writes: false,
            }
        };
        Track {
            layout: self.layout,
            scope,
        }
    }
}

/// One use: (schedule position, layout, stage, access, writes).
type UseAt = (
    usize,
    vk::ImageLayout,
    vk::PipelineStageFlags2,
    vk::AccessFlags2,
    bool,
);

fn groups(uses: &[UseAt]) -> Vec<Group> {
    let mut groups: Vec<Group> = Vec::new();
    for &(at, layout, stage, access, writes) in uses {
        match groups.last_mut() {
            Some(group) if !group.writes && !writes && group.layout == layout => {
                group.stage |= stage;
                group.access |= access;
            }
            _ => groups.push(Group {
                first: at,
                layout,
                stage,
                access,
                writes,
            }),
        }
    }
    groups
}

/// (src stage, src access, dst stage, dst access), or `None` when no barrier is needed.
type Dependency = (
    vk::PipelineStageFlags2,
    vk::AccessFlags2,
    vk::PipelineStageFlags2,
    vk::AccessFlags2,
);

fn dependency(
    previous: Scope,
    next_stage: vk::PipelineStageFlags2,
    next_access: vk::AccessFlags2,
    next_writes: bool,
    transition: bool,
) -> Option<Dependency> {
    let after_write = previous.writes;
    let write_after_read = next_writes && !previous.stage.is_empty();
    (transition || after_write || write_after_read).then_some((
        previous.stage,
        previous.access,
        next_stage,
        next_access,
    ))
}

/// The barriers of a schedule: before each pass (indexed by schedule position) and after the
/// last one.
pub(crate) struct Barriers {
    pub passes: Vec<PassBarriers>,
    pub final_images: Vec<ImageBarrier>,
    pub final_buffers: Vec<BufferBarrier>,
}

#[derive(Clone, Debug, Default)]
pub(crate) struct PassBarriers {
    pub images: Vec<ImageBarrier>,
    pub buffers: Vec<BufferBarrier>,
}

pub(crate) fn derive(
    declared: &Declarations,
    schedule: &[usize],
    uses: &[PassUses],
    images: &[PlannedImage],
    occupancy: &Occupancy,
) -> Barriers {
    let mut barriers = Barriers {
        passes: vec![PassBarriers::default(); schedule.len()],
        final_images: Vec::new(),
        final_buffers: Vec::new(),
    };
    derive_image_barriers(declared, schedule, uses, images, occupancy, &mut barriers);
    derive_buffer_barriers(declared, schedule, uses, &mut barriers);
    barriers
}

fn derive_image_barriers(
    declared: &Declarations,
    schedule: &[usize],
    uses: &[PassUses],
    images: &[PlannedImage],
    occupancy: &Occupancy,
    barriers: &mut Barriers,
) {
    let mut timelines: Vec<Vec<UseAt>> = vec![Vec::new(); images.len()];
    for (at, &pass) in schedule.iter().enumerate() {
        for u in &uses[pass].images {
            let sync = u.sync;
            timelines[u.image.0 as usize].push((
                at,
                sync.layout,
                sync.stage,
                sync.access,
                u.writes,
            ));
        }
    }
    // In order of first use, so an aliased image's earlier occupants are already tracked.
    let mut by_first_use: Vec<usize> = (0..images.len())
        .filter(|&i| images[i].lifetime.is_some())
        .collect();
    by_first_use.sort_by_key(|&i| images[i].lifetime);
    let mut last: Vec<Option<Track>> = vec![None; images.len()];
    for i in by_first_use {
        let image = &images[i];
        let (mut track, mut aliased_from) = match &declared.images[i].import {
            Some((initial, _)) => (Track::from_state(initial), None),
            None => {
                let scope = occupancy[i]
                    .iter()
                    .filter_map(|o| last[o.0 as usize].map(|t| t.scope))
                    .fold(Scope::NOTHING, Scope::union);
                (
                    Track {
                        layout: vk::ImageLayout::UNDEFINED,
                        scope,
                    },
                    image.previous_occupant,
                )
            }
        };
        for group in groups(&timelines[i]) {
            let transition = track.layout != group.layout;
            if let Some(dep) = dependency(
                track.scope,
                group.stage,
                group.access,
                group.writes,
                transition,
            ) {
                let barrier =
                    image_barrier(image, dep, track.layout, group.layout, aliased_from.take());
                barriers.passes[group.first].images.push(barrier);
            }
            track = group.track_after();
        }
        last[i] = Some(track);
    }
    for (i, image) in images.iter().enumerate() {
        let Some((initial, final_state)) = &declared.images[i].import else {
            continue;
        };
        let track = last[i].unwrap_or_else(|| Track::from_state(initial));
        // A final layout of UNDEFINED means "leave it as it is".
        let layout = match final_state.layout {
            vk::ImageLayout::UNDEFINED => track.layout,
            layout => layout,
        };
        let writes = !write_bits(final_state.access).is_empty();
        let transition = track.layout != layout;
        if let Some(dep) = dependency(
            track.scope,
            final_state.stage,
            final_state.access,
            writes,
            transition,
        ) {
            barriers
                .final_images
                .push(image_barrier(image, dep, track.layout, layout, None));
        }
    }
}

fn image_barrier(
    image: &PlannedImage,
    (src_stage, src_access, dst_stage, dst_access): Dependency,
    old_layout: vk::ImageLayout,
    new_layout: vk::ImageLayout,
    aliased_from: Option<ResourceId>,
) -> ImageBarrier {
    ImageBarrier {
        image: image.id,
        src_stage,
        src_access,
        dst_stage,
        dst_access,
        old_layout,
        new_layout,
        aspect: format_aspect(image.format),
        aliased_from,
    }
}

/// Buffers: the same groups without layouts. Nothing precedes a buffer's first use in the
/// frame; an imported buffer whose last use wrote is made visible to the host (readback).
fn derive_buffer_barriers(
    declared: &Declarations,
    schedule: &[usize],
    uses: &[PassUses],
    barriers: &mut Barriers,
) {
    let mut timelines: Vec<Vec<UseAt>> = vec![Vec::new(); declared.buffers.len()];
    for (at, &pass) in schedule.iter().enumerate() {
        for u in &uses[pass].buffers {
            let usage = u.usage;
            let no_layout = vk::ImageLayout::UNDEFINED;
            timelines[u.buffer.0 as usize].push((
                at,
                no_layout,
                usage.stages,
                usage.access,
                usage.writes,
            ));
        }
    }
    for (b, timeline) in timelines.iter().enumerate() {
        let buffer = ResourceId(b as u32);
        let mut scope = Scope::NOTHING;
        for group in groups(timeline) {
            if let Some(dep) = dependency(scope, group.stage, group.access, group.writes, false) {
                barriers.passes[group.first]
                    .buffers
                    .push(buffer_barrier(buffer, dep));
            }
            scope = group.track_after().scope;
        }
        if declared.buffers[b].imported && scope.writes {
            let dep = (
                scope.stage,
                scope.access,
                vk::PipelineStageFlags2::HOST,
                vk::AccessFlags2::HOST_READ,
            );
            barriers.final_buffers.push(buffer_barrier(buffer, dep));
        }
    }
}

fn buffer_barrier(
    buffer: ResourceId,
    (src_stage, src_access, dst_stage, dst_access): Dependency,
) -> BufferBarrier {
    BufferBarrier {
        buffer,
        src_stage,
        src_access,
        dst_stage,
        dst_access,
    }
}
