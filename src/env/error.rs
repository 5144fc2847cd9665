//! The one error type of the `env` module.

use std::path::PathBuf;

/// Everything that can go wrong while reading, writing or plotting an environment map.
///
/// `Display` is one line that names the file and says what is wrong with it, ready for a
/// command-line error message.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The file could not be read or written at the operating-system level.
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        /// What we were doing, e.g. "cannot read" or "cannot write".
        action: &'static str,
        source: std::io::Error,
    },
    /// The file name has no extension we can decode.
    #[error("{name}: unknown environment map extension (expected .hdr or .exr)")]
    UnknownExtension { name: String },
    /// The header announces a size that is zero, absurd, or larger than the file can hold.
    #[error("{name}: bad dimensions {width}x{height}: {reason}")]
    Dimensions {
        name: String,
        width: u64,
        height: u64,
        reason: String,
    },
    /// The file is not a readable Radiance HDR (bad signature, truncated, corrupt scanlines...).
    #[error("{name}: not a readable Radiance .hdr file: {reason}")]
    Hdr { name: String, reason: String },
    /// The file is not a readable OpenEXR image, or has no channels we can use.
    #[error("{name}: not a readable OpenEXR file: {reason}")]
    Exr { name: String, reason: String },
    /// Encoding an output image failed.
    #[error("{name}: cannot encode: {reason}")]
    Encode { name: String, reason: String },
}
