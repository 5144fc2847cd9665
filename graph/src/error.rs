//! Everything `compile()` can reject. Each error names the passes and resources involved, so
//! the message alone says where the frame declaration went wrong.

use crate::resource::ResourceId;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraphError {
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
