//! The per-video manifest (`manifests/<video_id>.json`): what one video gave — its status,
//! per-stage counts and times, and the images it wrote. The miner writes it last and
//! atomically, so it is also the "this video is done" mark a resumed run reads; merge and the
//! index read it from folders other jobs wrote, so [`parse_manifest`] checks every path in it.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::rejection::PairRejection;
use crate::safe_path::{check_file_name, check_relative, UnsafePath};

/// Frames `start..end` (0-based, end exclusive) of one shot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShotRange {
    /// First frame.
    pub start: usize,
    /// One past the last frame.
    pub end: usize,
}

/// Two 0-based frame indices of one shot, `first < second`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct FramePair {
    /// The earlier frame.
    pub first: usize,
    /// The later frame.
    pub second: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VideoStatus {
    /// Processed (possibly with zero images; `reason` then says why).
    Done,
    /// Could not be processed (unreadable, not a video, too short): goes to `failures.jsonl`.
    Failed,
}

/// Milliseconds per stage of one pair (features of both frames, matching, geometry, scoring).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PairTimings {
    pub features: f64,
    pub matching: f64,
    pub two_view: f64,
    pub scoring: f64,
}

/// Wall-clock milliseconds per stage of one video (summed over parallel work where noted).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StageTimings {
    /// Pass 1: decoding and shot detection.
    pub shots: f64,
    /// Pass 2 decoding.
    pub decode: f64,
    /// CPU time summed over frames.
    pub features: f64,
    /// CPU time summed over pairs.
    pub matching: f64,
    pub two_view: f64,
    pub scoring: f64,
    pub writing: f64,
    pub total: f64,
}

/// Per-stage counts of one video.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct VideoStats {
    pub frames_decoded: usize,
    pub width: u32,
    pub height: u32,
    pub shots: Vec<ShotRange>,
    pub pairs_planned: usize,
    /// The planned frame pairs (what a comparison with another pipeline needs to redo).
    pub pairs: Vec<FramePair>,
    pub frames_with_features: usize,
    /// Pairs rejected before or by the two-view engine, per reason.
    pub rejections: BTreeMap<PairRejection, usize>,
    pub reconstructions: usize,
    /// QANet scores of every reconstruction, in pair order (the report's histogram).
    pub scores: Vec<f64>,
    pub kept: usize,
    pub images: usize,
    pub point_pairs: usize,
    pub timings_ms: StageTimings,
}

/// One line of `records.jsonl`: the provenance of one written image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageRecord {
    /// As written in `index.csv` (relative to the dataset folder).
    pub image_path: String,
    pub annotation_path: String,
    /// The input path as given.
    pub video: String,
    pub video_id: String,
    /// 0-based index of the decoded frame in the video.
    pub frame: usize,
    /// The other frame of the reconstruction the pairs come from.
    pub paired_frame: usize,
    pub score: f64,
    pub focal_px: f64,
    pub focal_observable: bool,
    pub num_matches: usize,
    pub num_inliers: usize,
    /// Relative-depth pairs in the annotation.
    pub num_pairs: usize,
    pub width: u32,
    pub height: u32,
    pub timings_ms: PairTimings,
    pub annotation_sha256: String,
    pub depthmine_version: String,
    pub model_sha256: String,
}

/// `manifests/<video_id>.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VideoManifest {
    pub input: String,
    pub video_id: String,
    pub status: VideoStatus,
    /// Why a video failed, or why a processed one gave no image.
    pub reason: Option<String>,
    /// What went wrong without stopping the video (a decode error part-way through pass 2,
    /// SIFT failing on a frame): absent when nothing did.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    pub stats: VideoStats,
    pub images: Vec<ImageRecord>,
}

impl VideoManifest {
    pub fn new(input: String, video_id: String) -> Self {
        Self {
            input,
            video_id,
            status: VideoStatus::Done,
            reason: None,
            warnings: Vec::new(),
            stats: VideoStats::default(),
            images: Vec::new(),
        }
    }

    pub fn failed(mut self, reason: impl Into<String>) -> Self {
        self.status = VideoStatus::Failed;
        self.reason = Some(reason.into());
        self
    }

    /// Checks what a manifest from another job may not be trusted with: its video id is a plain
    /// file name, and every image and annotation path is relative, has no `..`, and lies in
    /// that video's own `images/<video_id>/` and `annotations/<video_id>/` folders.
    pub fn check_paths(&self) -> Result<(), UnsafePath> {
        check_file_name(&self.video_id)?;
        let images = format!("images/{}/", self.video_id);
        let annotations = format!("annotations/{}/", self.video_id);
        for r in &self.images {
            for (path, folder) in [(&r.image_path, &images), (&r.annotation_path, &annotations)] {
                check_relative(path)?;
                if !path.starts_with(folder.as_str()) || r.video_id != self.video_id {
                    return Err(UnsafePath {
                        value: path.clone(),
                        why: "not inside its video's own folder",
                    });
                }
            }
        }
        Ok(())
    }
}

/// Why a manifest's bytes were refused.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// Not the JSON of a video manifest.
    #[error("not a video manifest: {0}")]
    NotAManifest(#[from] serde_json::Error),
    /// A path in it would leave its video's folders.
    #[error(transparent)]
    UnsafePath(#[from] UnsafePath),
}

/// Parses a manifest's bytes and checks its paths ([`VideoManifest::check_paths`]).
pub fn parse_manifest(bytes: &[u8]) -> Result<VideoManifest, ManifestError> {
    let m: VideoManifest = serde_json::from_slice(bytes)?;
    m.check_paths()?;
    Ok(m)
}
