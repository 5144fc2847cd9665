//! Everything `compile()` can reject. Each error names the passes and resources involved and
//! the source lines that declared them (the builder's methods are `#[track_caller]`), so the
//! message alone says where the frame declaration went wrong, also for generated names such
//! as `light_batch_3`.

use std::fmt;
use std::panic::Location;

use crate::builder::Declarations;
use crate::resource::ResourceId;

/// Why `compile()` rejected a frame, and where the declarations it names were made.
///
/// Displays as the reason followed by the sites, for example
/// `pass 'tonemap' reads 'hdr', but no pass wrote it [pass 'tonemap' at src/frame.rs:40; its
/// use of 'hdr' at src/frame.rs:41; image 'hdr' at src/frame.rs:12]`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{kind}{}", SitesText(.sites))]
pub struct GraphError {
    /// What was wrong, naming the passes and resources involved.
    // Boxed: a `Result<Plan, GraphError>` stays small.
    pub kind: Box<ErrorKind>,
    /// The declarations involved, in the order the message names them.
    pub sites: Vec<Site>,
}

/// One declaration an error names: what it declared, and the caller's source location.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    /// "pass 'blit'", "image 'out'", "buffer 'readback'" or "its use of 'out'".
    pub what: String,
    /// The source location of the declaring call.
    pub at: &'static Location<'static>,
}

/// The reason a frame was rejected, naming the passes and resources.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ErrorKind {
    #[error("output size {width}x{height} is invalid: both sides must be at least 1")]
    /// `CompileOptions` asked for an output with a zero side.
    InvalidOutputSize {
        /// The output width asked for.
        width: u32,
        /// The output height asked for.
        height: u32,
    },

    #[error("resource '{resource}': {problem}")]
    /// An image or buffer description makes no sense (a zero size, an UNDEFINED format, too
    /// many mip levels, ...).
    InvalidDescription {
        /// The image or buffer described.
        resource: String,
        /// What is wrong with the description.
        problem: String,
    },

    #[error(
        "pass '{pass}' uses resource #{} of another render graph (a handle kept from an earlier frame?)",
        .resource.0
    )]
    /// A pass used a handle made by another graph, so it names nothing here.
    ForeignHandle {
        /// The pass that used the handle.
        pass: String,
        /// The id the handle carries, meaningful only in the graph that made it.
        resource: ResourceId,
    },

    #[error("pass '{pass}' reads '{resource}', but no pass wrote it")]
    /// A pass reads a transient's first version, which has no contents: no pass wrote it.
    ReadBeforeWrite {
        /// The pass that reads.
        pass: String,
        /// The resource it reads.
        resource: String,
    },

    #[error("pass '{pass}' loads '{resource}', but no pass wrote it")]
    /// A pass loads (`LoadOp::Load`) a transient's first version, which no pass wrote.
    LoadBeforeWrite {
        /// The pass that loads.
        pass: String,
        /// The attachment it loads.
        resource: String,
    },

    #[error(
        "pass '{pass}' uses version {version} of '{resource}', which no registered pass produced \
         (was a PassBuilder forgotten?)"
    )]
    /// A pass uses a version that no registered pass produced: the writer's `PassBuilder` was
    /// forgotten instead of dropped, so that pass was never registered.
    UnknownVersion {
        /// The pass that uses the version.
        pass: String,
        /// The resource the version belongs to.
        resource: String,
        /// The version it names.
        version: u32,
    },

    #[error(
        "pass '{pass}' uses version {version} of '{resource}', but pass '{superseded_by}' already \
         wrote a newer version (the handle is a stale clone)"
    )]
    /// A pass uses a version after another pass wrote the next one (a stale clone of the
    /// handle).
    StaleVersion {
        /// The pass that uses the superseded version.
        pass: String,
        /// The resource used.
        resource: String,
        /// The superseded version it names.
        version: u32,
        /// The pass that wrote the next version.
        superseded_by: String,
    },

    #[error("passes '{first}' and '{second}' both write version {version} of '{resource}'")]
    /// Two passes write the same version: both consumed one handle, one of them a clone.
    TwoWriters {
        /// The resource both write.
        resource: String,
        /// The version both would produce.
        version: u32,
        /// The pass that wrote it first, in declaration order.
        first: String,
        /// The pass that wrote it again.
        second: String,
    },

    #[error("dependency cycle: {}", cycle_text(.passes))]
    /// Passes that each wait on another, round in a circle, so none can run first.
    Cycle {
        /// The passes in dependency order: each must run before the next, the last before the
        /// first.
        passes: Vec<String>,
    },

    #[error("pass '{pass}' uses '{resource}' incompatibly: {problem}")]
    /// A pass uses a resource in a way that cannot work (two layouts at once, two attachment
    /// bindings, no pipeline stage named, ...).
    IncompatibleUsage {
        /// The pass with the faulty use.
        pass: String,
        /// The resource it uses.
        resource: String,
        /// What is wrong with the use.
        problem: String,
    },

    #[error(
        "pass '{pass}' uses '{resource}' as {usage}, which needs a {expected} format, \
         but its format is {format}"
    )]
    /// An attachment's format is of the wrong kind: a colour attachment with a depth format,
    /// or the other way round.
    FormatMismatch {
        /// The pass that binds the attachment.
        pass: String,
        /// The image bound.
        resource: String,
        /// How the pass uses it, e.g. "depth attachment".
        usage: &'static str,
        /// The kind of format that use needs: "colour" or "depth".
        expected: &'static str,
        /// The image's format, by its Debug name (e.g. `D32_SFLOAT`).
        format: String,
    },

    #[error(
        "pass '{pass}': attachments '{first}' ({}x{}) and '{second}' ({}x{}) differ in size",
        .first_size.0, .first_size.1, .second_size.0, .second_size.1
    )]
    /// A pass's attachments differ in size, but they must share one render area.
    AttachmentSizeMismatch {
        /// The pass that binds the attachments.
        pass: String,
        /// Its first attachment (colour attachments come before the depth attachment).
        first: String,
        /// The first attachment's size, (width, height) in texels.
        first_size: (u32, u32),
        /// An attachment whose size differs from the first's.
        second: String,
        /// That attachment's size, (width, height) in texels.
        second_size: (u32, u32),
    },

    #[error("pass '{pass}' has two depth attachments, '{first}' and '{second}'")]
    /// A pass binds two depth attachments; a pass has at most one.
    TwoDepthAttachments {
        /// The pass that binds them.
        pass: String,
        /// The depth attachment declared first.
        first: String,
        /// The depth attachment declared second.
        second: String,
    },

    #[error(
        "image '{image}': no memory estimate for format {format}; \
         pass CompileOptions::image_memory to ask the device"
    )]
    /// Without `CompileOptions::image_memory`, a transient's memory is estimated from a table
    /// of texel sizes, and its format is not in the table.
    UnknownFormatSize {
        /// The transient image.
        image: String,
        /// Its format, by its Debug name (e.g. `BC7_SRGB_BLOCK`).
        format: String,
    },
}

/// "'a' -> 'b' -> 'a'": the cycle closed back on its first pass.
fn cycle_text(passes: &[String]) -> String {
    let mut text: Vec<String> = passes.iter().map(|p| format!("'{p}'")).collect();
    if let Some(first) = text.first().cloned() {
        text.push(first);
    }
    text.join(" -> ")
}

impl ErrorKind {
    /// The passes the message names, and for each the resource it used wrongly (if any).
    fn passes(&self) -> Vec<(&str, Option<&str>)> {
        use ErrorKind::*;
        match self {
            InvalidOutputSize { .. } | InvalidDescription { .. } | UnknownFormatSize { .. } => {
                Vec::new()
            }
            ForeignHandle { pass, .. } => vec![(pass.as_str(), None)],
            ReadBeforeWrite { pass, resource }
            | LoadBeforeWrite { pass, resource }
            | UnknownVersion { pass, resource, .. }
            | IncompatibleUsage { pass, resource, .. }
            | FormatMismatch { pass, resource, .. } => {
                vec![(pass.as_str(), Some(resource.as_str()))]
            }
            StaleVersion {
                pass,
                resource,
                superseded_by,
                ..
            } => vec![
                (pass.as_str(), Some(resource.as_str())),
                (superseded_by.as_str(), Some(resource.as_str())),
            ],
            TwoWriters {
                resource,
                first,
                second,
                ..
            } => vec![
                (first.as_str(), Some(resource.as_str())),
                (second.as_str(), Some(resource.as_str())),
            ],
            Cycle { passes } => passes.iter().map(|p| (p.as_str(), None)).collect(),
            AttachmentSizeMismatch {
                pass,
                first,
                second,
                ..
            }
            | TwoDepthAttachments {
                pass,
                first,
                second,
            } => vec![
                (pass.as_str(), Some(first.as_str())),
                (pass.as_str(), Some(second.as_str())),
            ],
        }
    }

    /// The resources the message names.
    fn resources(&self) -> Vec<&str> {
        use ErrorKind::*;
        match self {
            InvalidOutputSize { .. } | ForeignHandle { .. } | Cycle { .. } => Vec::new(),
            InvalidDescription { resource, .. }
            | ReadBeforeWrite { resource, .. }
            | LoadBeforeWrite { resource, .. }
            | UnknownVersion { resource, .. }
            | StaleVersion { resource, .. }
            | TwoWriters { resource, .. }
            | IncompatibleUsage { resource, .. }
            | FormatMismatch { resource, .. } => vec![resource.as_str()],
            AttachmentSizeMismatch { first, second, .. }
            | TwoDepthAttachments { first, second, .. } => vec![first.as_str(), second.as_str()],
            UnknownFormatSize { image, .. } => vec![image.as_str()],
        }
    }
}

impl GraphError {
    /// `kind` with the sites of the declarations it names: each pass's `add_pass`, its use of
    /// the resource in question, and the resource's `create_*`/`import_*`.
    pub(crate) fn locate(kind: ErrorKind, declared: &Declarations) -> GraphError {
        let mut sites: Vec<Site> = Vec::new();
        let mut add = |site: Site| {
            if !sites.contains(&site) {
                sites.push(site);
            }
        };
        for (pass_name, resource) in kind.passes() {
            let Some(pass) = declared.passes.iter().find(|p| p.name == pass_name) else {
                continue;
            };
            add(Site {
                what: format!("pass '{pass_name}'"),
                at: pass.at,
            });
            let uses = resource.and_then(|resource| {
                pass.accesses
                    .iter()
                    .filter(|a| !a.is_foreign(declared))
                    .find(|a| declared.name_of(a.resource) == resource)
                    .map(|a| (resource, a.at))
            });
            if let Some((resource, at)) = uses {
                add(Site {
                    what: format!("its use of '{resource}'"),
                    at,
                });
            }
        }
        for name in kind.resources() {
            if let Some(site) = declared.resource_site(name) {
                add(site);
            }
        }
        GraphError {
            kind: Box::new(kind),
            sites,
        }
    }
}

/// " [pass 'a' at f.rs:1; image 'b' at f.rs:2]", or nothing without sites.
struct SitesText<'s>(&'s [Site]);

impl fmt::Display for SitesText<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, site) in self.0.iter().enumerate() {
            let separator = if i == 0 { " [" } else { "; " };
            write!(
                f,
                "{separator}{} at {}:{}",
                site.what,
                site.at.file(),
                site.at.line()
            )?;
        }
        if !self.0.is_empty() {
            write!(f, "]")?;
        }
        Ok(())
    }
}
