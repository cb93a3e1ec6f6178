//! Typed errors of the miner, each naming the file or folder.

use std::path::PathBuf;

/// What stopped a mining run (problems of one input do not: they give a failed manifest).
#[derive(Debug, thiserror::Error)]
pub enum MineError {
    /// The dataset folder: I/O, a bad `run.json`, a run with other options, the lock.
    #[error(transparent)]
    Dataset(#[from] depthmine_dataset::DatasetError),
    /// Reading or writing a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A file that is not what it should be (a records file, an image that cannot be encoded).
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Options that cannot work together.
    #[error("invalid options: {0}")]
    Options(String),
}

impl MineError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
