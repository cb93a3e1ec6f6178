//! Typed errors of the dataset pieces, each naming the file.

use std::path::PathBuf;

/// Why bytes are not what a format says, in words (the caller adds the file): the error of the
/// byte-level parsers (`.npy`, PFM, pose lists), which see no path.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ParseError(pub String);

impl From<String> for ParseError {
    fn from(message: String) -> Self {
        Self(message)
    }
}

impl From<&str> for ParseError {
    fn from(message: &str) -> Self {
        Self(message.to_string())
    }
}

impl From<ParseError> for String {
    fn from(e: ParseError) -> Self {
        e.0
    }
}

/// What went wrong, and in which file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// Reading or writing failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file's content is not what its format says.
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The folder holds a run made with other options, another model or another version.
    #[error("{}: this folder holds a run with other options or another model ({message}); mine into a new folder", path.display())]
    OptionsChanged {
        /// The folder's `run.json` (or the folder).
        path: PathBuf,
        /// What differs.
        message: String,
    },
    /// A video is in two folders being merged with different contents.
    #[error("merge: video {video_id} is in {} and {} with different contents", first.display(), second.display())]
    MergeConflict {
        /// The video.
        video_id: String,
        /// Its manifest in the first folder.
        first: PathBuf,
        /// Its manifest in the second.
        second: PathBuf,
    },
    /// Another process holds the folder's lock.
    #[error("{}: {holder}", path.display())]
    Locked {
        /// The folder.
        path: PathBuf,
        /// Who holds it, as far as the lock file says.
        holder: String,
    },
}

impl DatasetError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// A format error in `path`.
    pub fn format(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::Format {
            path: path.into(),
            message: message.into(),
        }
    }
}
