//! Typed errors of the miner, each naming the file or folder.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum MineError {
    #[error(transparent)]
    Dataset(#[from] depthmine_dataset::DatasetError),
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: {message}", path.display())]
    Format { path: PathBuf, message: String },
    #[error("{}: this folder holds a run with other options or another model ({message}); mine into a new folder", path.display())]
    OptionsChanged { path: PathBuf, message: String },
    #[error("invalid options: {0}")]
    Options(String),
    #[error("merge: video {video_id} is in {} and {} with different contents", first.display(), second.display())]
    MergeConflict {
        video_id: String,
        first: PathBuf,
        second: PathBuf,
    },
}

impl MineError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
