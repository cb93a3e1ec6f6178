//! Errors of the features crate; each names the image (or says it came from memory).

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum FeatureError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a readable image: {source}")]
    Decode { path: PathBuf, source: image::ImageError },
    #[error("{origin}: image is {width}×{height}; at least {min}×{min} pixels are needed")]
    TooSmall {
        origin: String,
        width: u32,
        height: u32,
        min: u32,
    },
    #[error("{origin}: image is {width}×{height}, larger than {max} pixels per side")]
    TooLarge {
        origin: String,
        width: u32,
        height: u32,
        max: u32,
    },
    #[error("{origin}: pixel buffer holds {found} values, {expected} expected")]
    BufferSize {
        origin: String,
        found: usize,
        expected: usize,
    },
    #[error("invalid options: {0}")]
    InvalidOptions(String),
    #[error("backend {0} is not compiled in (cargo feature)")]
    BackendUnavailable(&'static str),
    #[error("{backend} failed: {message}")]
    Backend { backend: &'static str, message: String },
}
