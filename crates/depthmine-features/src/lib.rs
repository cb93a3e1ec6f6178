//! # depthmine-features
//!
//! SIFT features per frame and matches per pair, the first stage of mining:
//!
//! ```text
//! image (file or memory) ─► GrayImage ─► SIFT (OpenCV │ kornia) ─► Features (RootSIFT, canonical order)
//! Features × Features ─► exact 2-NN (one GEMM) ─► ratio test ─► distance cap ─► mutual check ─► matches
//! frame ─► FlowFrame (320-column thumbnail, corners) ─► sparse_flow (Lucas–Kanade both ways) ─► median px
//! ```
//!
//! Features are computed once per frame and reused for every pair it is in.
//! The default backend is OpenCV's SIFT (cargo feature `opencv`); the pure-Rust
//! kornia backend (feature `kornia`) lets depthmine build without OpenCV.

#![warn(missing_docs)]

mod backend;
mod error;
mod features;
mod flow;
#[cfg(any(feature = "opencv", test))]
mod gaussian_blur;
mod gray_image;
mod matching;
mod options;
mod round;
#[cfg(any(feature = "opencv", test))]
mod sift_descriptor;
#[cfg(any(feature = "opencv", test))]
mod sift_detect;

pub use error::FeatureError;
pub use features::{normalize_descriptor, Features, Keypoint, DESCRIPTOR_LEN, DESCRIPTOR_STEPS};
pub use flow::{
    flow_below, length_quantile, sparse_flow, track_lengths, FlowBelow, FlowFrame, FlowOptions, SparseFlow,
    FLOW_REFERENCE_WIDTH_PX,
};
pub use gray_image::GrayImage;
pub use matching::{match_features, FeatureMatch};
pub use options::{Backend, CapOrder, MatchOptions, SiftCode, SiftOptions, CAP_REFERENCE_PIXELS};

/// Extracts SIFT features of `image` with `backend`.
pub fn extract_features(image: &GrayImage, options: &SiftOptions, backend: Backend) -> Result<Features, FeatureError> {
    options.validate()?;
    let (keypoints, raw) = match backend {
        #[cfg(feature = "opencv")]
        Backend::OpenCv => backend::opencv::detect_and_compute(image, options)?,
        #[cfg(feature = "kornia")]
        Backend::Kornia => backend::kornia::detect_and_compute(image, options)?,
        #[allow(unreachable_patterns)]
        other => return Err(FeatureError::BackendUnavailable(other.name())),
    };
    Ok(Features::from_raw(
        image.width,
        image.height,
        keypoints,
        &raw,
        options.root_sift,
        options.cap_for(image.width, image.height),
        options.cap_order,
    ))
}

/// Sets how many threads the backend's parallel loops use (process-wide).
pub fn set_backend_threads(threads: usize) {
    #[cfg(feature = "opencv")]
    backend::opencv::set_threads(threads);
    #[cfg(not(feature = "opencv"))]
    let _ = threads;
}
