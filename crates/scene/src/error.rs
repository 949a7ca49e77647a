//! The one error type of the scene crate.

use std::path::PathBuf;

/// Everything that can go wrong reading or writing a scene. Every variant names the file, and
/// where the culprit is inside it, the JSON path (`accessors[3]`, `nodes[7].matrix`).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file (or a file it references) could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The glTF JSON or GLB container is malformed or fails glTF validation.
    #[error("{path}: invalid glTF: {message}")]
    Gltf {
        /// The file.
        path: PathBuf,
        /// What the parser said, including its JSON path where it gives one.
        message: String,
    },
    /// The file parses but its content is wrong (out-of-range data, NaN, missing buffers).
    #[error("{path}: {json_path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// JSON path of the culprit.
        json_path: String,
        /// What is wrong.
        message: String,
    },
    /// A scene could not be written.
    #[error("{path}: cannot write: {message}")]
    Write {
        /// The output file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, SceneError>;
