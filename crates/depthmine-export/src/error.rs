//! The one error type of the exporters: every variant names the file it concerns.

use std::path::PathBuf;

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A dataset file (index, record, annotation) is malformed.
    #[error("{}: {message}", path.display())]
    BadDataset {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An error of the dataset format's own readers and writers.
    #[error(transparent)]
    Dataset(#[from] depthmine_dataset::DatasetError),
    /// The reconstruction does not fit the matches it is exported with.
    #[error("reconstruction and matches disagree: {0}")]
    Mismatch(String),
    /// An option is out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
}

impl ExportError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> ExportError {
        let path = path.into();
        move |source| ExportError::Io { path, source }
    }

    pub(crate) fn bad(path: impl Into<PathBuf>, message: impl Into<String>) -> ExportError {
        ExportError::BadDataset {
            path: path.into(),
            message: message.into(),
        }
    }
}
