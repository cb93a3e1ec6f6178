//! Typed errors, each naming the file and, where there is one, the line.

use std::path::PathBuf;

/// What went wrong in the depth network's data, model or options, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum DepthError {
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A line of a dataset file is malformed.
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// An image could not be read.
    #[error("{}: {message}", path.display())]
    Image {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A model file is not what it should be.
    #[error("{}: {message}", path.display())]
    Model {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Options that cannot work.
    #[error("invalid options: {0}")]
    Options(String),
    /// A tensor's values could not be read back from the device.
    #[error("reading a tensor back failed: {0}")]
    ReadBack(String),
}
