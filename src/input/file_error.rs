//! Why a file a user handed us cannot be used: it could not be read, or its text is not what it
//! should be. Both name the file.

use std::path::PathBuf;

/// A file that could not be read, or whose content is unusable.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The text is not usable.
    #[error("{path}: {problem}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
}
