//! `compile()`: declarations in, a plain-data [`Plan`] out. No device is involved.
//!
//! [`plan_frame`] calls one function per phase, in order; each phase reads what the earlier
//! ones produced and nothing else. The short phases are here; the longer ones have a file
//! each: versions (2), pass_uses (5), alias (9), barriers (10), assemble (the plan).

mod alias;
mod assemble;
mod barriers;
mod pass_uses;
mod versions;

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use ash::vk;

use crate::builder::{Declarations, ImageDecl, ResourceKey};
use crate::error::{ErrorKind, GraphError};
use crate::plan::{Plan, PlannedImage};
use crate::resource::{ImageExtent, ResourceId};

pub(crate) use pass_uses::PassUses;
use versions::VersionTable;

/// Asks the device for an image's memory: (size, alignment) in bytes.
pub type ImageMemory<'a> = dyn Fn(&PlannedImage) -> (u64, u64) + 'a;

/// What `compile()` needs besides the declarations: the output size and how to place memory.
pub struct CompileOptions<'a> {
    /// Width of the output in pixels, which output-relative images scale.
    pub output_width: u32,
    /// Height of the output in pixels, which output-relative images scale.
    pub output_height: u32,
    /// (size, alignment) in bytes of an image's memory; the recorder passes a closure that asks
    /// the device (vkGetDeviceImageMemoryRequirements, no image created). `None`: an estimate
    /// from texel size, alignment 4096 (used in tests).
    pub image_memory: Option<&'a ImageMemory<'a>>,
    /// Let transients whose lifetimes do not overlap share memory.
    pub alias_transients: bool,
}

impl CompileOptions<'_> {
    /// Aliasing on, memory estimated.
    pub fn new(output_width: u32, output_height: u32) -> Self {
        Self {
            output_width,
            output_height,
            image_memory: None,
            alias_transients: true,
        }
    }
}

/// Alignment of the estimated image memory when the device is not asked.
pub const ESTIMATE_ALIGNMENT: u64 = 4096;

/// The frame's plan, or the first mistake found with the source lines of the declarations it
/// names.
pub(crate) fn plan_frame(
    declared: &Declarations,
    options: &CompileOptions,
) -> Result<Plan, GraphError> {
    run_phases(declared, options).map_err(|kind| GraphError::locate(kind, declared))
}

/// The chapter plan: each phase in the order it runs.
fn run_phases(declared: &Declarations, options: &CompileOptions) -> Result<Plan, ErrorKind> {
    let extents = resolve_descriptions(declared, options)?;
    let versions = versions::link_versions(declared)?;
    let dependencies = find_dependencies(&versions);
    let order = order_passes(declared, &dependencies)?;
    let uses = pass_uses::merge_usages(declared, &extents)?;
    let live = cull_passes(declared, &versions, &dependencies, &uses);
    let schedule: Vec<usize> = order.into_iter().filter(|&pass| live[pass]).collect();
    let lifetimes = compute_lifetimes(declared, &schedule, &uses);
    let mut images = plan_images(declared, &extents, &schedule, &uses, &lifetimes.images);
    let (memory, occupancy) = alias::place_transients(&mut images, options)?;
    let barriers = barriers::derive(declared, &schedule, &uses, &images, &occupancy);
    Ok(assemble::assemble_plan(
        declared,
        options,
        assemble::PlanParts {
            versions,
            uses,
            live,
            schedule,
            lifetimes,
            images,
            memory,
            barriers,
        },
    ))
}

// ---- Phase 1: descriptions -------------------------------------------------------------

/// Every image's size for this output, after checking each description makes sense.
fn resolve_descriptions(
    declared: &Declarations,
    options: &CompileOptions,
) -> Result<Vec<(u32, u32)>, ErrorKind> {
    let output = (options.output_width, options.output_height);
    if output.0 == 0 || output.1 == 0 {
        return Err(ErrorKind::InvalidOutputSize {
            width: output.0,
            height: output.1,
        });
    }
    for buffer in &declared.buffers {
        if buffer.desc.size == 0 {
            return Err(invalid(&buffer.name, "size must be at least 1 byte".into()));
        }
    }
    declared
        .images
        .iter()
        .map(|image| resolve_image(image, output))
        .collect()
}

fn resolve_image(image: &ImageDecl, output: (u32, u32)) -> Result<(u32, u32), ErrorKind> {
    let desc = &image.desc;
    let problem = match desc.extent {
        _ if desc.format == vk::Format::UNDEFINED => Some("format is UNDEFINED".to_owned()),
        _ if desc.layers == 0 => Some("layers must be at least 1".to_owned()),
        ImageExtent::Absolute { width, height } if width == 0 || height == 0 => {
            Some(format!("size {width}x{height} has a zero side"))
        }
        ImageExtent::OutputRelative { scale } if !(scale.is_finite() && scale > 0.0) => {
            Some(format!("scale {scale} is not a positive number"))
        }
        _ => None,
    };
    if let Some(problem) = problem {
        return Err(invalid(&image.name, problem));
    }
    let (width, height) = desc.extent.resolve(output);
    let full_chain = 32 - width.max(height).leading_zeros();
    if desc.mip_levels == 0 || desc.mip_levels > full_chain {
        let problem = format!(
            "mip_levels {} is outside 1..={full_chain} for {width}x{height}",
            desc.mip_levels
        );
        return Err(invalid(&image.name, problem));
    }
    Ok((width, height))
}

fn invalid(resource: &str, problem: String) -> ErrorKind {
    ErrorKind::InvalidDescription {
        resource: resource.to_owned(),
        problem,
    }
}

// ---- Phase 3: dependencies -------------------------------------------------------------

/// `from` must run before `to`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) struct Dependency {
    pub from: usize,
    pub to: usize,
    /// `to` uses what `from` wrote (read-after-write); otherwise only the order matters
    /// (write-after-write over discarded contents, write-after-read).
    pub carries_data: bool,
}

fn find_dependencies(versions: &VersionTable) -> Vec<Dependency> {
    let mut dependencies = Vec::new();
    for resource in versions.all() {
        for (index, version) in resource.iter().enumerate() {
            let next = resource
                .get(index + 1)
                .and_then(|n| n.writer.map(|w| (w, n)));
            if let Some(writer) = version.writer {
                for &reader in &version.readers {
                    dependencies.push(Dependency {
                        from: writer,
                        to: reader,
                        carries_data: true,
                    });
                }
                if let Some((next_writer, next)) = next {
                    let carries_data = next.writer_keeps_previous;
                    dependencies.push(Dependency {
                        from: writer,
                        to: next_writer,
                        carries_data,
                    });
                }
            }
            if let Some((next_writer, _)) = next {
                for &reader in &version.readers {
                    dependencies.push(Dependency {
                        from: reader,
                        to: next_writer,
                        carries_data: false,
                    });
                }
            }
        }
    }
    dependencies
}

// ---- Phase 4: order --------------------------------------------------------------------

/// Topological order (Kahn), lowest declaration index first among the ready passes.
pub(crate) fn order_passes(
    declared: &Declarations,
    dependencies: &[Dependency],
) -> Result<Vec<usize>, ErrorKind> {
    let count = declared.passes.len();
    let mut waiting_on = vec![0usize; count];
    let mut successors = vec![Vec::new(); count];
    for dependency in dependencies {
        successors[dependency.from].push(dependency.to);
        waiting_on[dependency.to] += 1;
    }
    let mut ready: BinaryHeap<Reverse<usize>> = (0..count)
        .filter(|&p| waiting_on[p] == 0)
        .map(Reverse)
        .collect();
    let mut order = Vec::with_capacity(count);
    while let Some(Reverse(pass)) = ready.pop() {
        order.push(pass);
        for &next in &successors[pass] {
            waiting_on[next] -= 1;
            if waiting_on[next] == 0 {
                ready.push(Reverse(next));
            }
        }
    }
    if order.len() < count {
        let cycle = find_cycle(count, dependencies, &order);
        let passes = cycle
            .into_iter()
            .map(|p| declared.passes[p].name.clone())
            .collect();
        return Err(ErrorKind::Cycle { passes });
    }
    Ok(order)
}

/// A cycle among the passes Kahn could not order. Each of them waits on another unordered
/// pass, so walking backwards from any of them must come round.
fn find_cycle(count: usize, dependencies: &[Dependency], ordered: &[usize]) -> Vec<usize> {
    let mut done = vec![false; count];
    for &pass in ordered {
        done[pass] = true;
    }
    let waits_on = |pass: usize| {
        dependencies
            .iter()
            .find(|d| d.to == pass && !done[d.from])
            .map(|d| d.from)
    };
    let mut path: Vec<usize> = Vec::new();
    let mut current = (0..count).find(|&p| !done[p]);
    while let Some(pass) = current {
        if let Some(start) = path.iter().position(|&p| p == pass) {
            let mut cycle = path.split_off(start);
            cycle.reverse();
            return cycle;
        }
        path.push(pass);
        current = waits_on(pass);
    }
    path
}

// ---- Phase 6: culling ------------------------------------------------------------------

/// Keeps the sinks (side effects, presents, writers of imported resources' final versions)
/// and every pass whose output they use, directly or not.
fn cull_passes(
    declared: &Declarations,
    versions: &VersionTable,
    dependencies: &[Dependency],
    uses: &[PassUses],
) -> Vec<bool> {
    let mut live: Vec<bool> = declared
        .passes
        .iter()
        .zip(uses)
        .map(|(pass, uses)| pass.side_effect || uses.presents)
        .collect();
    let image_keys = (0..declared.images.len()).map(|i| ResourceKey::Image(ResourceId(i as u32)));
    let buffer_keys =
        (0..declared.buffers.len()).map(|b| ResourceKey::Buffer(ResourceId(b as u32)));
    for key in image_keys
        .chain(buffer_keys)
        .filter(|&key| declared.is_imported(key))
    {
        if let Some(writer) = versions.of(key).last().and_then(|v| v.writer) {
            live[writer] = true;
        }
    }
    let mut pending: Vec<usize> = (0..live.len()).filter(|&p| live[p]).collect();
    while let Some(pass) = pending.pop() {
        for dependency in dependencies
            .iter()
            .filter(|d| d.to == pass && d.carries_data)
        {
            if !live[dependency.from] {
                live[dependency.from] = true;
                pending.push(dependency.from);
            }
        }
    }
    live
}

// ---- Phase 7: lifetimes ----------------------------------------------------------------

/// First and last position in the schedule at which each resource is used.
pub(crate) struct Lifetimes {
    pub images: Vec<Option<(usize, usize)>>,
    pub buffers: Vec<Option<(usize, usize)>>,
}

fn compute_lifetimes(declared: &Declarations, schedule: &[usize], uses: &[PassUses]) -> Lifetimes {
    let mut lifetimes = Lifetimes {
        images: vec![None; declared.images.len()],
        buffers: vec![None; declared.buffers.len()],
    };
    let extend = |lifetime: &mut Option<(usize, usize)>, at: usize| {
        *lifetime = Some(lifetime.map_or((at, at), |(first, _)| (first, at)));
    };
    for (at, &pass) in schedule.iter().enumerate() {
        for image in &uses[pass].images {
            extend(&mut lifetimes.images[image.image.0 as usize], at);
        }
        for buffer in &uses[pass].buffers {
            extend(&mut lifetimes.buffers[buffer.buffer.0 as usize], at);
        }
    }
    lifetimes
}

// ---- Phase 8: image usage flags --------------------------------------------------------

/// The planned images, each with the union of the usage flags its live passes need.
fn plan_images(
    declared: &Declarations,
    extents: &[(u32, u32)],
    schedule: &[usize],
    uses: &[PassUses],
    lifetimes: &[Option<(usize, usize)>],
) -> Vec<PlannedImage> {
    let mut usage = vec![vk::ImageUsageFlags::empty(); declared.images.len()];
    for &pass in schedule {
        for image in &uses[pass].images {
            usage[image.image.0 as usize] |= image.sync.usage;
        }
    }
    declared
        .images
        .iter()
        .enumerate()
        .map(|(index, decl)| PlannedImage {
            id: ResourceId(index as u32),
            name: decl.name.clone(),
            format: decl.desc.format,
            width: extents[index].0,
            height: extents[index].1,
            layers: decl.desc.layers,
            mip_levels: decl.desc.mip_levels,
            usage: usage[index],
            imported: decl.import.is_some(),
            lifetime: lifetimes[index],
            alias: None,
            previous_occupant: None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builder::{PassDecl, PassKind};
    use crate::resource::GraphTag;

    fn passes(names: &[&str]) -> Declarations {
        let pass = |name: &&str| PassDecl {
            name: (*name).to_owned(),
            kind: PassKind::Graphics,
            accesses: Vec::new(),
            side_effect: false,
            at: std::panic::Location::caller(),
        };
        Declarations {
            tag: GraphTag::fresh(),
            images: Vec::new(),
            buffers: Vec::new(),
            passes: names.iter().map(pass).collect(),
        }
    }

    fn edge(from: usize, to: usize) -> Dependency {
        Dependency {
            from,
            to,
            carries_data: true,
        }
    }

    // Versioned handles make a cycle between passes impossible to declare (every dependency
    // points forward in declaration order), so the ordering phase is driven directly here.
    #[test]
    fn a_cycle_names_its_passes_in_dependency_order() {
        let declared = passes(&["a", "b", "c", "d"]);
        let dependencies = [edge(0, 1), edge(1, 2), edge(2, 0), edge(3, 0)];
        let error = order_passes(&declared, &dependencies).unwrap_err();
        assert_eq!(
            error,
            ErrorKind::Cycle {
                passes: vec!["b".into(), "c".into(), "a".into()]
            }
        );
        assert_eq!(
            error.to_string(),
            "dependency cycle: 'b' -> 'c' -> 'a' -> 'b'"
        );
    }

    #[test]
    fn ties_are_broken_by_declaration_order() {
        let declared = passes(&["a", "b", "c", "d"]);
        // d must run first; a, b, c are then free.
        let dependencies = [edge(3, 0), edge(3, 2)];
        assert_eq!(
            order_passes(&declared, &dependencies).unwrap(),
            vec![1, 3, 0, 2]
        );
    }
}
