//! The one error type of the scene module. Every variant names the file it is about, and its
//! `Display` is a single line, so the CLI can print it as the whole diagnostic.

use std::path::PathBuf;

/// Why a scene, a scene file or a model could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be opened or read.
    #[error("{}: cannot read file: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// The scene file is not valid TOML or does not match the scene schema (this includes
    /// unknown keys, which `message` names).
    #[error("{}: line {line}, column {column}: {message}", path.display())]
    Syntax {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },

    /// A value in the scene file (or set by a command-line override) is out of range.
    #[error("{}: {field}: {message}", path.display())]
    InvalidValue {
        path: PathBuf,
        /// Dotted key of the offending value, e.g. `camera.fov_y_deg` or `object[1].scale`.
        field: String,
        message: String,
    },

    /// A model file is not usable glTF 2.0 (unreadable structure, bad accessor, bad data).
    #[error("{}: {message}", path.display())]
    Model { path: PathBuf, message: String },
}

impl SceneError {
    pub(crate) fn invalid(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        SceneError::InvalidValue {
            path: path.into(),
            field: field.into(),
            message: message.into(),
        }
    }

    pub(crate) fn model(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        SceneError::Model {
            path: path.into(),
            message: one_line(&message.into()),
        }
    }
}

/// Collapses a possibly multi-line message from a dependency into one line.
pub(crate) fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}
