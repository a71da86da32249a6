//! Error types of the library: every error names the file (or input) and the problem, on one line.

use std::path::{Path, PathBuf};

/// Library-wide result type.
pub type Result<T> = std::result::Result<T, Error>;

/// What went wrong, and where. `Display` is always a single line.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A point cloud file could not be read or written.
    #[error("{}: bad point cloud: {detail}", path.display())]
    PointCloud { path: PathBuf, detail: String },
    /// An image (colour or depth) could not be read or written, or has the wrong size/format.
    #[error("{}: bad image: {detail}", path.display())]
    Image { path: PathBuf, detail: String },
    /// A pose or matrix file is malformed, non-finite or not rigid.
    #[error("{}: bad pose: {detail}", path.display())]
    Pose { path: PathBuf, detail: String },
    /// An RGB-D sequence folder is incomplete or of an unknown layout.
    #[error("{}: bad sequence: {detail}", path.display())]
    Sequence { path: PathBuf, detail: String },
    /// Plain file-system failure.
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    /// Invalid argument or geometry that cannot be processed.
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    pub fn cloud(path: &Path, detail: impl Into<String>) -> Self {
        Error::PointCloud { path: path.to_path_buf(), detail: one_line(detail.into()) }
    }
    pub fn image(path: &Path, detail: impl Into<String>) -> Self {
        Error::Image { path: path.to_path_buf(), detail: one_line(detail.into()) }
    }
    pub fn pose(path: &Path, detail: impl Into<String>) -> Self {
        Error::Pose { path: path.to_path_buf(), detail: one_line(detail.into()) }
    }
    pub fn sequence(path: &Path, detail: impl Into<String>) -> Self {
        Error::Sequence { path: path.to_path_buf(), detail: one_line(detail.into()) }
    }
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io { path: path.to_path_buf(), source }
    }
}

/// Collapses every run of whitespace (newlines, tabs) into one space so that messages from
/// third-party parsers stay on one line.
pub fn one_line(s: String) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
