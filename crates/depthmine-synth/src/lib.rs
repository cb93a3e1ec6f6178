//! # depthmine-synth
//!
//! Synthetic RGB-D videos with exact ground truth, made to provoke every way
//! two-view SfM fails on Internet video (docs/architecture.md §1, training data flow):
//!
//! ```text
//! seed ─► scenario + room of textured quads, boxes, spheres + camera path + photometry
//!      ─► ray casting per frame (depth = hit distance along a z = 1 ray, so exact)
//!      ─► exposure / noise / blur ─► TUM layout (rgb/, depth/ 1/5000 m, groundtruth.txt,
//!         intrinsics.txt, mask/ for moving objects, scenario.json)
//! ```
//!
//! Deterministic per seed: the same options give byte-identical files.

#![warn(missing_docs)]

mod lens;
mod render;
mod scenario;
mod scene;
mod texture;
mod tilt;
mod writer;

use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use lens::Lens;
pub use render::{render_frame, RenderedFrame};
pub use scenario::{draw_scene, CameraPath, Photometry, Scenario, SceneSpec};
pub use scene::{Object, Shape};
pub use texture::{Photo, Texture};
pub use tilt::Tilt;
pub use writer::write_sequence;

/// Options of one synthetic sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthOptions {
    /// Seed of every random choice.
    pub seed: u64,
    /// Frames. Default 30.
    pub frames: usize,
    /// Default 320×240.
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// `None` (default): drawn from the seed, all scenarios equally likely.
    pub scenario: Option<Scenario>,
    /// Range of the horizontal field of view, degrees. Default 30–100.
    pub hfov_range_deg: (f64, f64),
    /// Bound of the radial distortion [`Lens::k1`], drawn per sequence in ±this. Default 0
    /// (pinhole); at most 0.3.
    pub distortion_k1_max: f64,
    /// Bound of the rolling-shutter readout [`Lens::readout_frames`], frame intervals, drawn
    /// per sequence in [0, this]. Default 0 (global shutter); at most 1.
    pub readout_max_frames: f64,
    /// Bound of the camera's fixed pitch off level ([`Tilt`]), degrees, drawn per sequence in
    /// ±this (the roll in ±half of it). Default 0 (level); at most 45.
    pub tilt_max_deg: f64,
}

impl Default for SynthOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            frames: 30,
            width: 320,
            height: 240,
            scenario: None,
            hfov_range_deg: (30.0, 100.0),
            distortion_k1_max: 0.0,
            readout_max_frames: 0.0,
            tilt_max_deg: 0.0,
        }
    }
}

/// Why a sequence could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// Reading or writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An image could not be read or written.
    #[error("{path}: {message}")]
    Image {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Options that cannot work.
    #[error("invalid options: {0}")]
    InvalidOptions(String),
    /// The output folder exists and is not empty.
    #[error("{0} exists and is not empty")]
    OutputExists(PathBuf),
}

impl SynthOptions {
    /// Checks the options.
    pub fn validate(&self) -> Result<(), SynthError> {
        if self.frames < 2 || self.frames > 100_000 {
            return Err(SynthError::InvalidOptions("frames must be in 2..=100000".into()));
        }
        if self.width < 16 || self.height < 16 || self.width > 8192 || self.height > 8192 {
            return Err(SynthError::InvalidOptions(format!(
                "size {}×{} out of 16..=8192",
                self.width, self.height
            )));
        }
        let (a, b) = self.hfov_range_deg;
        if !(a > 1.0 && a <= b && b < 170.0) {
            return Err(SynthError::InvalidOptions(
                "hfov range must satisfy 1 < min ≤ max < 170".into(),
            ));
        }
        if !(0.0..=0.3).contains(&self.distortion_k1_max) {
            return Err(SynthError::InvalidOptions("distortion bound must be in 0..=0.3".into()));
        }
        if !(0.0..=1.0).contains(&self.readout_max_frames) {
            return Err(SynthError::InvalidOptions(
                "rolling-shutter readout bound must be in 0..=1 frame intervals".into(),
            ));
        }
        if !(0.0..=45.0).contains(&self.tilt_max_deg) {
            return Err(SynthError::InvalidOptions(
                "tilt bound must be in 0..=45 degrees".into(),
            ));
        }
        Ok(())
    }
}

/// Loads the photographs of a texture folder (PNG/JPEG; others skipped), sorted by name,
/// downscaled to at most 512 px per side.
pub fn load_photos(dir: &Path) -> Result<Vec<Arc<Photo>>, SynthError> {
    let entries = std::fs::read_dir(dir).map_err(|e| SynthError::Io {
        path: dir.to_path_buf(),
        source: e,
    })?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .is_some_and(|e| ["png", "jpg", "jpeg"].contains(&e.to_string_lossy().to_lowercase().as_str()))
        })
        .collect();
    paths.sort();
    let mut photos = Vec::new();
    for p in paths {
        let img = image::open(&p).map_err(|e| SynthError::Image {
            path: p.clone(),
            message: e.to_string(),
        })?;
        let img = if img.width().max(img.height()) > 512 {
            img.resize(512, 512, image::imageops::FilterType::Triangle)
        } else {
            img
        };
        let rgb = img.to_rgb8();
        photos.push(Arc::new(Photo {
            width: rgb.width() as usize,
            height: rgb.height() as usize,
            rgb: rgb.pixels().map(|p| p.0.map(|c| f32::from(c) / 255.0)).collect(),
        }));
    }
    Ok(photos)
}

/// What was generated.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SynthSummary {
    /// The scenario drawn.
    pub scenario: Scenario,
    /// Horizontal field of view, degrees.
    pub hfov_deg: f64,
    /// Focal length, pixels.
    pub focal_px: f64,
    /// Frames written.
    pub frames: usize,
    /// Objects that move.
    pub moving_objects: usize,
    /// The lens drawn.
    pub lens: Lens,
    /// The camera's tilt drawn.
    pub tilt: Tilt,
}
