//! Typed errors of frame input, each naming the file.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("{}: no such file or folder", path.display())]
    Missing { path: PathBuf },
    #[error("{}: empty file (0 bytes)", path.display())]
    Empty { path: PathBuf },
    #[error("{}: cannot open as a video: {message}", path.display())]
    Open { path: PathBuf, message: String },
    #[error("{}: no video stream", path.display())]
    NoVideoStream { path: PathBuf },
    #[error("{}: decoding failed at frame {frame}: {message}", path.display())]
    Decode {
        path: PathBuf,
        frame: usize,
        message: String,
    },
    #[error("{}: absurd frame size {width}×{height}", path.display())]
    AbsurdSize { path: PathBuf, width: u32, height: u32 },
    #[error("{}: {message}", path.display())]
    Image { path: PathBuf, message: String },
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
}
