//! `compile()`: declarations in, a plain-data [`Plan`] out. No device is involved.
//!
//! [`plan_frame`] calls one function per phase, in order; each phase reads what the earlier
//! ones produced and nothing else.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use ash::vk;

use crate::alias::{self, Interval};
use crate::barriers::{self, Barriers};
use crate::builder::{Access, Declarations, LoadOp, PassDecl, ResourceKey, Usage};
use crate::error::GraphError;
use crate::plan::{
    AliasSlot, Attachment, CulledPass, ImageUse, MemoryReport, Plan, PlannedBuffer, PlannedImage,
    PlannedPass,
};
use crate::resource::{ImageExtent, PassId, ResourceId};
use crate::usage::{format_class, texel_bytes, BufferUsage, FormatClass, ImageSync, ImageUsage};

pub struct CompileOptions<'a> {
    pub output_width: u32,
    pub output_height: u32,
    /// (size, alignment) in bytes of an image's memory; the recorder passes a closure that asks
    /// the device (vkGetDeviceImageMemoryRequirements, no image created). `None`: an estimate
    /// from texel size, alignment 4096 (used in tests).
    pub image_memory: Option<&'a dyn Fn(&PlannedImage) -> (u64, u64)>,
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

/// The chapter plan: each phase in the order it runs.
pub(crate) fn plan_frame(
    declared: &Declarations,
    options: &CompileOptions,
) -> Result<Plan, GraphError> {
    let extents = resolve_descriptions(declared, options)?;
    let versions = link_versions(declared)?;
    let dependencies = find_dependencies(&versions);
    let order = order_passes(declared, &dependencies)?;
    let uses = merge_usages(declared, &extents)?;
    let live = cull_passes(declared, &versions, &dependencies, &uses);
    let schedule: Vec<usize> = order.into_iter().filter(|&pass| live[pass]).collect();
    let lifetimes = compute_lifetimes(declared, &schedule, &uses);
    let mut images = plan_images(declared, &extents, &schedule, &uses, &lifetimes.images);
    let (memory, occupancy) = place_transients(&mut images, options)?;
    let barriers = barriers::derive(declared, &schedule, &uses, &images, &occupancy);
    Ok(assemble_plan(
        declared,
        options,
        PlanParts {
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
) -> Result<Vec<(u32, u32)>, GraphError> {
    let output = (options.output_width, options.output_height);
    if output.0 == 0 || output.1 == 0 {
        return Err(GraphError::InvalidOutputSize {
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
        .map(|image| {
            let desc = &image.desc;
            if desc.format == vk::Format::UNDEFINED {
                return Err(invalid(&image.name, "format is UNDEFINED".into()));
            }
            match desc.extent {
                ImageExtent::Absolute { width, height } if width == 0 || height == 0 => {
                    return Err(invalid(
                        &image.name,
                        format!("size {width}x{height} has a zero side"),
                    ));
                }
                ImageExtent::OutputRelative { scale } if !(scale.is_finite() && scale > 0.0) => {
                    return Err(invalid(
                        &image.name,
                        format!("scale {scale} is not a positive number"),
                    ));
                }
                _ => {}
            }
            let (width, height) = desc.extent.resolve(output);
            let full_chain = 32 - width.max(height).leading_zeros();
            if desc.layers == 0 {
                return Err(invalid(&image.name, "layers must be at least 1".into()));
            }
            if desc.mip_levels == 0 || desc.mip_levels > full_chain {
                let problem = format!(
                    "mip_levels {} is outside 1..={full_chain} for {width}x{height}",
                    desc.mip_levels
                );
                return Err(invalid(&image.name, problem));
            }
            Ok((width, height))
        })
        .collect()
}

fn invalid(resource: &str, problem: String) -> GraphError {
    GraphError::InvalidDescription {
        resource: resource.to_owned(),
        problem,
    }
}

// ---- Phase 2: versions -----------------------------------------------------------------

/// Who produced one version of a resource, and who read it.
#[derive(Clone, Debug, Default)]
pub(crate) struct Version {
    /// `None` for version 0: the initial contents (imported) or nothing (transient).
    pub writer: Option<usize>,
    /// The writer builds on the previous version (Load, read-modify-write, partial write).
    pub writer_keeps_previous: bool,
    /// Passes that use this version without writing it.
    pub readers: Vec<usize>,
}

/// For every resource, its versions in order.
pub(crate) struct VersionTable {
    images: Vec<Vec<Version>>,
    buffers: Vec<Vec<Version>>,
}

impl VersionTable {
    pub fn of(&self, key: ResourceKey) -> &[Version] {
        match key {
            ResourceKey::Image(id) => &self.images[id.0 as usize],
            ResourceKey::Buffer(id) => &self.buffers[id.0 as usize],
        }
    }

    fn of_mut(&mut self, key: ResourceKey) -> &mut Vec<Version> {
        match key {
            ResourceKey::Image(id) => &mut self.images[id.0 as usize],
            ResourceKey::Buffer(id) => &mut self.buffers[id.0 as usize],
        }
    }

    fn all(&self) -> impl Iterator<Item = &Vec<Version>> {
        self.images.iter().chain(&self.buffers)
    }
}

/// Follows the handles in declaration order. A write must consume the newest version (else
/// two passes write one version); a read must name the newest version, unless its own pass is
/// the one that superseded it (read-modify-write).
fn link_versions(declared: &Declarations) -> Result<VersionTable, GraphError> {
    let initial = || vec![Version::default()];
    let mut table = VersionTable {
        images: declared.images.iter().map(|_| initial()).collect(),
        buffers: declared.buffers.iter().map(|_| initial()).collect(),
    };
    for (pass, decl) in declared.passes.iter().enumerate() {
        if let Some(access) = decl.accesses.iter().find(|a| a.is_foreign(declared)) {
            let resource = ResourceId(access.resource.index() as u32);
            return Err(GraphError::ForeignHandle {
                pass: decl.name.clone(),
                resource,
            });
        }
        // Writes first, so a read of the version this pass replaces is seen as its own.
        let (writes, reads): (Vec<&Access>, Vec<&Access>) =
            decl.accesses.iter().partition(|a| a.usage.writes());
        for access in writes {
            link_write(declared, &mut table, pass, access)?;
        }
        for access in reads {
            link_read(declared, &mut table, pass, access)?;
        }
    }
    Ok(table)
}

fn link_write(
    declared: &Declarations,
    table: &mut VersionTable,
    pass: usize,
    access: &Access,
) -> Result<(), GraphError> {
    let name = |p: usize| declared.passes[p].name.clone();
    let resource = declared.name_of(access.resource).to_owned();
    let versions = table.of_mut(access.resource);
    let version = access.version as usize;
    let newest = versions.len() - 1;
    if version > newest {
        return Err(GraphError::UnknownVersion {
            pass: name(pass),
            resource,
            version: access.version,
        });
    }
    if version < newest {
        return match versions[version + 1].writer {
            Some(first) if first == pass => Err(GraphError::IncompatibleUsage {
                pass: name(pass),
                resource,
                problem: format!("version {} is written twice", access.version),
            }),
            first => Err(GraphError::TwoWriters {
                resource,
                version: access.version + 1,
                first: first.map_or_else(|| "<none>".into(), name),
                second: name(pass),
            }),
        };
    }
    if access.usage.needs_contents()
        && versions[version].writer.is_none()
        && !declared.is_imported(access.resource)
    {
        return Err(GraphError::LoadBeforeWrite {
            pass: name(pass),
            resource,
        });
    }
    versions.push(Version {
        writer: Some(pass),
        writer_keeps_previous: access.usage.keeps_contents(),
        readers: Vec::new(),
    });
    Ok(())
}

fn link_read(
    declared: &Declarations,
    table: &mut VersionTable,
    pass: usize,
    access: &Access,
) -> Result<(), GraphError> {
    let name = |p: usize| declared.passes[p].name.clone();
    let resource = declared.name_of(access.resource).to_owned();
    let versions = table.of_mut(access.resource);
    let version = access.version as usize;
    let newest = versions.len() - 1;
    if version > newest {
        return Err(GraphError::UnknownVersion {
            pass: name(pass),
            resource,
            version: access.version,
        });
    }
    if version < newest {
        let next = &mut versions[version + 1];
        return match next.writer {
            Some(writer) if writer == pass => {
                next.writer_keeps_previous = true;
                Ok(())
            }
            writer => Err(GraphError::StaleVersion {
                pass: name(pass),
                resource,
                version: access.version,
                superseded_by: writer.map_or_else(|| "<none>".into(), name),
            }),
        };
    }
    if versions[version].writer.is_none() && !declared.is_imported(access.resource) {
        return Err(GraphError::ReadBeforeWrite {
            pass: name(pass),
            resource,
        });
    }
    let readers = &mut versions[version].readers;
    if readers.last() != Some(&pass) {
        readers.push(pass);
    }
    Ok(())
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
) -> Result<Vec<usize>, GraphError> {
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
        return Err(GraphError::Cycle { passes });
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

// ---- Phase 5: usages per pass ----------------------------------------------------------

/// All of one pass's uses of one image, merged: several reads in one layout become one use.
#[derive(Clone, Debug)]
pub(crate) struct MergedImageUse {
    pub image: ResourceId,
    pub sync: ImageSync,
    pub writes: bool,
    /// Uses the previous contents (for DOT's read edges).
    pub reads: bool,
    /// The first usage declared, for error messages.
    first_usage: &'static str,
    is_attachment: bool,
}

#[derive(Clone, Debug)]
pub(crate) struct MergedBufferUse {
    pub buffer: ResourceId,
    pub usage: BufferUsage,
    pub reads: bool,
}

#[derive(Clone, Debug)]
pub(crate) struct AttachmentUse {
    pub image: ResourceId,
    pub load: LoadOp,
    pub read_only: bool,
    /// The version the pass starts from.
    pub version: u32,
}

/// Everything one pass does, checked and merged.
#[derive(Clone, Debug, Default)]
pub(crate) struct PassUses {
    pub images: Vec<MergedImageUse>,
    pub buffers: Vec<MergedBufferUse>,
    pub color_attachments: Vec<AttachmentUse>,
    pub depth_attachment: Option<AttachmentUse>,
    pub render_extent: Option<(u32, u32)>,
    pub presents: bool,
}

fn merge_usages(
    declared: &Declarations,
    extents: &[(u32, u32)],
) -> Result<Vec<PassUses>, GraphError> {
    declared
        .passes
        .iter()
        .map(|pass| merge_pass_usages(declared, extents, pass))
        .collect()
}

fn merge_pass_usages(
    declared: &Declarations,
    extents: &[(u32, u32)],
    pass: &PassDecl,
) -> Result<PassUses, GraphError> {
    let mut uses = PassUses::default();
    for access in &pass.accesses {
        match (&access.usage, access.resource) {
            (Usage::Image(usage), ResourceKey::Image(image)) => {
                uses.add_image(declared, pass, image, access.version, usage)?
            }
            (Usage::Buffer(usage), ResourceKey::Buffer(buffer)) => {
                uses.add_buffer(declared, pass, buffer, *usage)?
            }
            // The builder pairs image usages with image handles only.
            _ => {}
        }
    }
    uses.render_extent = attachment_extent(declared, extents, pass, &uses)?;
    Ok(uses)
}

impl PassUses {
    fn add_image(
        &mut self,
        declared: &Declarations,
        pass: &PassDecl,
        image: ResourceId,
        version: u32,
        usage: &ImageUsage,
    ) -> Result<(), GraphError> {
        let decl = &declared.images[image.0 as usize];
        let incompatible = |problem: String| GraphError::IncompatibleUsage {
            pass: pass.name.clone(),
            resource: decl.name.clone(),
            problem,
        };
        if let Some(needed) = usage.format_class() {
            if needed != format_class(decl.desc.format) {
                return Err(GraphError::FormatMismatch {
                    pass: pass.name.clone(),
                    resource: decl.name.clone(),
                    usage: usage.describe(),
                    expected: match needed {
                        FormatClass::Color => "colour",
                        FormatClass::Depth => "depth",
                    },
                    format: format!("{:?}", decl.desc.format),
                });
            }
        }
        if usage.named_stages().is_some_and(|stages| stages.is_empty()) {
            return Err(incompatible(format!(
                "no pipeline stage named for the {}",
                usage.describe()
            )));
        }
        let sync = usage.sync();
        let is_attachment = usage.format_class().is_some();
        match self.images.iter_mut().find(|u| u.image == image) {
            Some(merged) => {
                if merged.sync.layout != sync.layout {
                    return Err(incompatible(format!(
                        "used as {} ({:?}) and as {} ({:?}) in one pass",
                        merged.first_usage,
                        merged.sync.layout,
                        usage.describe(),
                        sync.layout
                    )));
                }
                if merged.is_attachment && is_attachment {
                    return Err(incompatible(format!(
                        "bound as two attachments ({} and {})",
                        merged.first_usage,
                        usage.describe()
                    )));
                }
                merged.sync.stage |= sync.stage;
                merged.sync.access |= sync.access;
                merged.sync.usage |= sync.usage;
                merged.writes |= usage.writes();
                merged.reads |= usage.needs_contents();
                merged.is_attachment |= is_attachment;
            }
            None => self.images.push(MergedImageUse {
                image,
                sync,
                writes: usage.writes(),
                reads: usage.needs_contents(),
                first_usage: usage.describe(),
                is_attachment,
            }),
        }
        self.presents |= matches!(usage, ImageUsage::Present);
        let attachment = |load, read_only| AttachmentUse {
            image,
            load,
            read_only,
            version,
        };
        let depth = match *usage {
            ImageUsage::ColorAttachment { load } => {
                self.color_attachments.push(attachment(load, false));
                None
            }
            ImageUsage::DepthAttachment { load } => Some(attachment(load, false)),
            ImageUsage::ReadOnlyDepth => Some(attachment(LoadOp::Load, true)),
            _ => None,
        };
        if let Some(depth) = depth {
            if let Some(first) = &self.depth_attachment {
                return Err(GraphError::TwoDepthAttachments {
                    pass: pass.name.clone(),
                    first: declared.images[first.image.0 as usize].name.clone(),
                    second: decl.name.clone(),
                });
            }
            self.depth_attachment = Some(depth);
        }
        Ok(())
    }

    fn add_buffer(
        &mut self,
        declared: &Declarations,
        pass: &PassDecl,
        buffer: ResourceId,
        usage: BufferUsage,
    ) -> Result<(), GraphError> {
        let incompatible = |problem: String| GraphError::IncompatibleUsage {
            pass: pass.name.clone(),
            resource: declared.buffers[buffer.0 as usize].name.clone(),
            problem,
        };
        let writes = !crate::usage::write_bits(usage.access).is_empty();
        if usage.stages.is_empty() {
            return Err(incompatible("no pipeline stage named".into()));
        }
        if usage.writes != writes {
            let problem = if usage.writes {
                format!("write_buffer names no write access ({:?})", usage.access)
            } else {
                format!("read_buffer names a write access ({:?})", usage.access)
            };
            return Err(incompatible(problem));
        }
        match self.buffers.iter_mut().find(|u| u.buffer == buffer) {
            Some(merged) => {
                merged.usage.stages |= usage.stages;
                merged.usage.access |= usage.access;
                merged.usage.writes |= usage.writes;
                merged.reads |= !usage.writes;
            }
            None => self.buffers.push(MergedBufferUse {
                buffer,
                usage,
                reads: !usage.writes,
            }),
        }
        Ok(())
    }

    fn attachments(&self) -> impl Iterator<Item = &AttachmentUse> {
        self.color_attachments.iter().chain(&self.depth_attachment)
    }
}

/// The attachments' common size: they must all agree.
fn attachment_extent(
    declared: &Declarations,
    extents: &[(u32, u32)],
    pass: &PassDecl,
    uses: &PassUses,
) -> Result<Option<(u32, u32)>, GraphError> {
    let mut attachments = uses.attachments().map(|a| a.image);
    let Some(first) = attachments.next() else {
        return Ok(None);
    };
    let size = extents[first.0 as usize];
    for other in attachments {
        let other_size = extents[other.0 as usize];
        if other_size != size {
            return Err(GraphError::AttachmentSizeMismatch {
                pass: pass.name.clone(),
                first: declared.images[first.0 as usize].name.clone(),
                first_size: size,
                second: declared.images[other.0 as usize].name.clone(),
                second_size: other_size,
            });
        }
    }
    Ok(Some(size))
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

// ---- Phase 9: aliasing -----------------------------------------------------------------

/// For each image, the transients that used its memory earlier in the frame (latest last).
pub(crate) type Occupancy = Vec<Vec<ResourceId>>;

/// Places the used transients in one allocation, sharing memory where lifetimes allow (if
/// enabled), and reports the bytes with and without aliasing.
fn place_transients(
    images: &mut [PlannedImage],
    options: &CompileOptions,
) -> Result<(MemoryReport, Occupancy), GraphError> {
    let transients: Vec<usize> = (0..images.len())
        .filter(|&i| !images[i].imported && images[i].lifetime.is_some())
        .collect();
    let intervals = transients
        .iter()
        .map(|&i| {
            let image = &images[i];
            let (size, alignment) = match options.image_memory {
                Some(ask_device) => ask_device(image),
                None => estimate_memory(image)?,
            };
            let lifetime = image.lifetime.unwrap_or_default();
            Ok(Interval {
                lifetime,
                size,
                alignment: alignment.max(1),
            })
        })
        .collect::<Result<Vec<_>, GraphError>>()?;
    let aliased = alias::place_aliased(&intervals);
    let unaliased = alias::place_consecutive(&intervals);
    let chosen = if options.alias_transients {
        &aliased
    } else {
        &unaliased
    };
    let mut occupancy: Occupancy = vec![Vec::new(); images.len()];
    for (k, &i) in transients.iter().enumerate() {
        let earlier: Vec<ResourceId> = alias::earlier_occupants(&intervals, &chosen.offsets, k)
            .into_iter()
            .map(|other| images[transients[other]].id)
            .collect();
        images[i].alias = Some(AliasSlot {
            offset: chosen.offsets[k],
            size: intervals[k].size,
        });
        images[i].previous_occupant = earlier.last().copied();
        occupancy[i] = earlier;
    }
    let memory = MemoryReport {
        aliasing: options.alias_transients,
        aliased_bytes: aliased.heap_bytes,
        unaliased_bytes: unaliased.heap_bytes,
        heap_bytes: chosen.heap_bytes,
        heap_alignment: intervals.iter().map(|i| i.alignment).max().unwrap_or(1),
        transient_images: transients.len(),
    };
    Ok((memory, occupancy))
}

/// Texel size times texels over all mips and layers, aligned to [`ESTIMATE_ALIGNMENT`].
fn estimate_memory(image: &PlannedImage) -> Result<(u64, u64), GraphError> {
    let texel = texel_bytes(image.format).ok_or_else(|| GraphError::UnknownFormatSize {
        image: image.name.clone(),
        format: format!("{:?}", image.format),
    })?;
    let texels: u64 = (0..image.mip_levels)
        .map(|level| {
            let side = |s: u32| u64::from((s >> level).max(1));
            side(image.width) * side(image.height)
        })
        .sum();
    Ok((texel * texels * u64::from(image.layers), ESTIMATE_ALIGNMENT))
}

// ---- Phase 10 is barriers.rs; phase 11: the plan ---------------------------------------

struct PlanParts {
    versions: VersionTable,
    uses: Vec<PassUses>,
    live: Vec<bool>,
    schedule: Vec<usize>,
    lifetimes: Lifetimes,
    images: Vec<PlannedImage>,
    memory: MemoryReport,
    barriers: Barriers,
}

fn assemble_plan(declared: &Declarations, options: &CompileOptions, parts: PlanParts) -> Plan {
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
    let Barriers {
        mut passes,
        final_images,
        final_buffers,
    } = barriers;
    let planned = schedule
        .iter()
        .zip(passes.iter_mut())
        .map(|(&pass, barriers)| {
            let decl = &declared.passes[pass];
            let pass_uses = &uses[pass];
            let edges = Edges::of(pass_uses);
            let attachment = |a: &AttachmentUse| plan_attachment(declared, &versions, &live, a);
            PlannedPass {
                id: PassId(pass as u32),
                name: decl.name.clone(),
                kind: decl.kind,
                image_barriers: std::mem::take(&mut barriers.images),
                buffer_barriers: std::mem::take(&mut barriers.buffers),
                color_attachments: pass_uses.color_attachments.iter().map(attachment).collect(),
                depth_attachment: pass_uses.depth_attachment.as_ref().map(attachment),
                render_extent: pass_uses.render_extent,
                image_uses: pass_uses
                    .images
                    .iter()
                    .map(|u| ImageUse {
                        image: u.image,
                        layout: u.sync.layout,
                        stage: u.sync.stage,
                        access: u.sync.access,
                    })
                    .collect(),
                reads: edges.reads,
                writes: edges.writes,
                buffer_reads: edges.buffer_reads,
                buffer_writes: edges.buffer_writes,
            }
        })
        .collect();
    let culled = (0..declared.passes.len())
        .filter(|&pass| !live[pass])
        .map(|pass| {
            let edges = Edges::of(&uses[pass]);
            let image_names = edges
                .writes
                .iter()
                .map(|id| declared.images[id.0 as usize].name.clone());
            let buffer_names = edges
                .buffer_writes
                .iter()
                .map(|id| declared.buffers[id.0 as usize].name.clone());
            CulledPass {
                id: PassId(pass as u32),
                name: declared.passes[pass].name.clone(),
                unread_outputs: image_names.chain(buffer_names).collect(),
                reads: edges.reads,
                writes: edges.writes,
                buffer_reads: edges.buffer_reads,
                buffer_writes: edges.buffer_writes,
            }
        })
        .collect();
    let buffers = declared
        .buffers
        .iter()
        .enumerate()
        .map(|(index, decl)| PlannedBuffer {
            id: ResourceId(index as u32),
            name: decl.name.clone(),
            size: decl.desc.size,
            usage: schedule
                .iter()
                .flat_map(|&pass| &uses[pass].buffers)
                .filter(|u| u.buffer.0 as usize == index)
                .fold(vk::BufferUsageFlags::empty(), |flags, u| {
                    flags | u.usage.usage_flags()
                }),
            imported: decl.imported,
            lifetime: lifetimes.buffers[index],
        })
        .collect();
    Plan {
        output_width: options.output_width,
        output_height: options.output_height,
        passes: planned,
        culled,
        images,
        buffers,
        final_barriers: final_images,
        final_buffer_barriers: final_buffers,
        memory,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builder::PassKind;
    use crate::resource::GraphTag;

    fn passes(names: &[&str]) -> Declarations {
        let pass = |name: &&str| PassDecl {
            name: (*name).to_owned(),
            kind: PassKind::Graphics,
            accesses: Vec::new(),
            side_effect: false,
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
            GraphError::Cycle {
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
