//! Typed errors of frame input, each naming the file.

use std::path::PathBuf;

/// Why frames could not be read, naming the input.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// The input does not exist.
    #[error("{}: no such file or folder", path.display())]
    Missing {
        /// The file or folder.
        path: PathBuf,
    },
    /// The input is an empty file.
    #[error("{}: empty file (0 bytes)", path.display())]
    Empty {
        /// The file or folder.
        path: PathBuf,
    },
    /// FFmpeg cannot open it as a video.
    #[error("{}: cannot open as a video: {message}", path.display())]
    Open {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The file has no video stream.
    #[error("{}: no video stream", path.display())]
    NoVideoStream {
        /// The file or folder.
        path: PathBuf,
    },
    /// Decoding failed part-way.
    #[error("{}: decoding failed at frame {frame}: {message}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// 0-based index of the frame that failed.
        frame: usize,
        /// FFmpeg's message.
        message: String,
    },
    /// The frame size is larger than any real video (a corrupt header).
    #[error("{}: absurd frame size {width}×{height}", path.display())]
    AbsurdSize {
        /// The file or folder.
        path: PathBuf,
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// An image of a folder could not be read.
    #[error("{}: {message}", path.display())]
    Image {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Reading failed.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}
