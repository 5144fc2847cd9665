//! Phase 5 of `compile()`: each pass's uses of each resource, checked and merged.

use crate::builder::{Declarations, LoadOp, PassDecl, ResourceKey, Usage};
use crate::error::ErrorKind;
use crate::resource::ResourceId;
use crate::usage::{format_class, write_bits, BufferUsage, FormatClass, ImageSync, ImageUsage};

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

pub(crate) fn merge_usages(
    declared: &Declarations,
    extents: &[(u32, u32)],
) -> Result<Vec<PassUses>, ErrorKind> {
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
) -> Result<PassUses, ErrorKind> {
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
    ) -> Result<(), ErrorKind> {
        let decl = &declared.images[image.0 as usize];
        let incompatible = |problem: String| ErrorKind::IncompatibleUsage {
            pass: pass.name.clone(),
            resource: decl.name.clone(),
            problem,
        };
        if let Some(needed) = usage.format_class() {
            if needed != format_class(decl.desc.format) {
                return Err(ErrorKind::FormatMismatch {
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
        if matches!(usage, ImageUsage::Present) && decl.import.is_none() {
            return Err(incompatible(
                "only an imported (swapchain) image can be presented".into(),
            ));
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
                return Err(ErrorKind::TwoDepthAttachments {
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
    ) -> Result<(), ErrorKind> {
        let incompatible = |problem: String| ErrorKind::IncompatibleUsage {
            pass: pass.name.clone(),
            resource: declared.buffers[buffer.0 as usize].name.clone(),
            problem,
        };
        let writes = !write_bits(usage.access).is_empty();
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
) -> Result<Option<(u32, u32)>, ErrorKind> {
    let mut attachments = uses.attachments().map(|a| a.image);
    let Some(first) = attachments.next() else {
        return Ok(None);
    };
    let size = extents[first.0 as usize];
    for other in attachments {
        let other_size = extents[other.0 as usize];
        if other_size != size {
            return Err(ErrorKind::AttachmentSizeMismatch {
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
