//! Why a golden case could not be validated, rendered, checked or blessed.

use std::path::PathBuf;

use super::case::MAX_NAME_CHARS;

/// A case the manifest must not hold (checked before anything renders).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CaseError {
    /// The name is empty.
    #[error("a case has an empty name")]
    EmptyName,
    /// The name is not safe as a file name.
    #[error("case name `{0}` may only use letters, digits, `_` and `-` (at most {MAX_NAME_CHARS})")]
    BadName(String),
    /// A field is out of range or malformed.
    #[error("case `{case}`: {problem}")]
    Field {
        /// The case's name.
        case: String,
        /// What is wrong, naming the field.
        problem: String,
    },
}

/// Why producing, checking or blessing goldens failed.
#[derive(Debug, thiserror::Error)]
pub enum GoldenError {
    /// The case is invalid.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// A name asked for is not in the manifest.
    #[error("no golden case named `{0}`")]
    UnknownCase(String),
    /// Blessing was asked for under CI.
    #[error("refusing to bless goldens when the CI environment variable is set")]
    BlessUnderCi,
    /// The case's avatar did not load.
    #[error(transparent)]
    Avatar(#[from] crate::avatar::LoadError),
    /// The renderer refused the case's settings.
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// An image could not be encoded or written.
    #[error(transparent)]
    Image(#[from] crate::output::exr::ImageWriteError),
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] crate::output::atomic::WriteError),
    /// A file or directory could not be read or made.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The failure.
        source: std::io::Error,
    },
    /// Pixels could not be encoded or decoded as PNG.
    #[error("PNG: {0}")]
    Png(String),
    /// The case cannot be produced from this avatar (a round trip without landmark anchors).
    #[error("{0}")]
    Unsupported(String),
    /// The round trip behind a round-trip sheet failed.
    #[error("round trip: {0}")]
    RoundTrip(String),
    /// Rendering one case for blessing failed.
    #[error("{case}: rendering failed: {source}")]
    Bless {
        /// The case's name.
        case: String,
        /// Why.
        source: Box<GoldenError>,
    },
    /// The results could not be serialised.
    #[error("results.json: {0}")]
    Json(#[from] serde_json::Error),
}

impl GoldenError {
    /// An I/O failure at `path`.
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| GoldenError::Io { path, source }
    }
}
