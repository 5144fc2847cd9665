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
    pub at: &'static Location<'static>,
}

/// The reason a frame was rejected, naming the passes and resources.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ErrorKind {
    #[error("output size {width}x{height} is invalid: both sides must be at least 1")]
    InvalidOutputSize { width: u32, height: u32 },

    #[error("resource '{resource}': {problem}")]
    InvalidDescription { resource: String, problem: String },

    #[error(
        "pass '{pass}' uses resource #{} of another render graph (a handle kept from an earlier frame?)",
        .resource.0
    )]
    ForeignHandle { pass: String, resource: ResourceId },

    #[error("pass '{pass}' reads '{resource}', but no pass wrote it")]
    ReadBeforeWrite { pass: String, resource: String },

    #[error("pass '{pass}' loads '{resource}', but no pass wrote it")]
    LoadBeforeWrite { pass: String, resource: String },

    #[error(
        "pass '{pass}' uses version {version} of '{resource}', which no registered pass produced \
         (was a PassBuilder forgotten?)"
    )]
    UnknownVersion {
        pass: String,
        resource: String,
        version: u32,
    },

    #[error(
        "pass '{pass}' uses version {version} of '{resource}', but pass '{superseded_by}' already \
         wrote a newer version (the handle is a stale clone)"
    )]
    StaleVersion {
        pass: String,
        resource: String,
        version: u32,
        superseded_by: String,
    },

    #[error("passes '{first}' and '{second}' both write version {version} of '{resource}'")]
    TwoWriters {
        resource: String,
        version: u32,
        first: String,
        second: String,
    },

    #[error("dependency cycle: {}", cycle_text(.passes))]
    Cycle { passes: Vec<String> },

    #[error("pass '{pass}' uses '{resource}' incompatibly: {problem}")]
    IncompatibleUsage {
        pass: String,
        resource: String,
        problem: String,
    },

    #[error(
        "pass '{pass}' uses '{resource}' as {usage}, which needs a {expected} format, \
         but its format is {format}"
    )]
    FormatMismatch {
        pass: String,
        resource: String,
        usage: &'static str,
        expected: &'static str,
        format: String,
    },

    #[error(
        "pass '{pass}': attachments '{first}' ({}x{}) and '{second}' ({}x{}) differ in size",
        .first_size.0, .first_size.1, .second_size.0, .second_size.1
    )]
    AttachmentSizeMismatch {
        pass: String,
        first: String,
        first_size: (u32, u32),
        second: String,
        second_size: (u32, u32),
    },

    #[error("pass '{pass}' has two depth attachments, '{first}' and '{second}'")]
    TwoDepthAttachments {
        pass: String,
        first: String,
        second: String,
    },

    #[error(
        "image '{image}': no memory estimate for format {format}; \
         pass CompileOptions::image_memory to ask the device"
    )]
    UnknownFormatSize { image: String, format: String },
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
