//! Errors of the features crate; each names the image (or says it came from memory).

use std::path::PathBuf;

/// Why features could not be computed, naming the image.
#[derive(Debug, thiserror::Error)]
pub enum FeatureError {
    /// Reading the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not an image the decoder reads.
    #[error("{path}: not a readable image: {source}")]
    Decode {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: image::ImageError,
    },
    /// The image is smaller than SIFT can use.
    #[error("{origin}: image is {width}×{height}; at least {min}×{min} pixels are needed")]
    TooSmall {
        /// Where the image came from (a path, or a description).
        origin: String,
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// The smallest side allowed, pixels.
        min: u32,
    },
    /// The image is larger than the backends accept.
    #[error("{origin}: image is {width}×{height}, larger than {max} pixels per side")]
    TooLarge {
        /// Where the image came from.
        origin: String,
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// The largest side allowed, pixels.
        max: u32,
    },
    /// A pixel buffer does not match its stated size.
    #[error("{origin}: pixel buffer holds {found} values, {expected} expected")]
    BufferSize {
        /// Where the buffer came from.
        origin: String,
        /// Values present.
        found: usize,
        /// Values expected.
        expected: usize,
    },
    /// Options that cannot work.
    #[error("invalid options: {0}")]
    InvalidOptions(String),
    /// The backend was not compiled in (a cargo feature).
    #[error("backend {0} is not compiled in (cargo feature)")]
    BackendUnavailable(&'static str),
    /// The backend reported an error.
    #[error("{backend} failed: {message}")]
    Backend {
        /// The backend.
        backend: &'static str,
        /// What is wrong.
        message: String,
    },
}
