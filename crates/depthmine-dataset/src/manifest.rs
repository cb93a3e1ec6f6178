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

/// A planned pair the pre-screen dropped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScreenedPair {
    /// The earlier frame.
    pub first: usize,
    /// The later frame.
    pub second: usize,
    /// The flow between the two the screen judged by (the quantile of the tracked corners'
    /// displacements, `PrescreenOptions::quantile`), pixels at 320 columns.
    pub flow_px: f32,
    /// The corners tracked both ways that gave it.
    pub tracks: usize,
}

/// Whether a video was processed.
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
    /// SIFT of both frames.
    pub features: f64,
    /// Descriptor matching.
    pub matching: f64,
    /// The two-view reconstruction.
    pub two_view: f64,
    /// The QANet score (its share of the batch).
    pub scoring: f64,
}

/// Wall-clock milliseconds per stage of one video (summed over parallel work where noted).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StageTimings {
    /// Shot detection and pair planning (on every frame's preview; until 0.5.0 a first
    /// decoding pass of its own, decoding included).
    pub shots: f64,
    /// Decoding and colour conversion (one pass since 0.5.0).
    pub decode: f64,
    /// The pre-screen before SIFT (thumbnails and sparse flow; CPU time summed over frames and
    /// pairs). Absent in manifests before 0.6.0.
    #[serde(default)]
    pub screen: f64,
    /// CPU time summed over frames.
    pub features: f64,
    /// CPU time summed over pairs.
    pub matching: f64,
    /// Two-view reconstructions (summed over pairs).
    pub two_view: f64,
    /// QANet scoring.
    pub scoring: f64,
    /// Writing images and annotations.
    pub writing: f64,
    /// The whole video (wall clock).
    pub total: f64,
}

/// Per-stage counts of one video.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct VideoStats {
    /// Frames decoded.
    pub frames_decoded: usize,
    /// Working width, pixels.
    pub width: u32,
    /// Working height, pixels.
    pub height: u32,
    /// The shots found.
    pub shots: Vec<ShotRange>,
    /// Frame pairs planned.
    pub pairs_planned: usize,
    /// The planned frame pairs (what a comparison with another pipeline needs to redo).
    pub pairs: Vec<FramePair>,
    /// The planned pairs the pre-screen dropped before SIFT (`mine --min-flow-px`), with the
    /// flow it measured. Empty when it did not run (and in older manifests).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub screened_out: Vec<ScreenedPair>,
    /// Frames SIFT succeeded on.
    pub frames_with_features: usize,
    /// Pairs rejected before or by the two-view engine, per reason.
    pub rejections: BTreeMap<PairRejection, usize>,
    /// Pairs reconstructed (and scored).
    pub reconstructions: usize,
    /// QANet scores of every reconstruction, in pair order (the report's histogram).
    pub scores: Vec<f64>,
    /// Cross-reconstruction agreement of every reconstruction, in the order of `scores`: the
    /// share of keypoint pairs whose depth order agrees with the other reconstructions of its
    /// frames (no GT needed; `null` without a partner). Empty in manifests written before it existed.
    #[serde(default)]
    pub agreement: Vec<Option<f64>>,
    /// Under a relative keep rule (`mine --keep-top-fraction`), the score cutoff that applied
    /// to each reconstruction, in the order of `scores`: it was kept when its score reached both
    /// this and τ. Empty under the absolute rule alone (and in older manifests).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub relative_cutoffs: Vec<f64>,
    /// When the relative rule ranks by something other than the score (`mine --rank-by
    /// fused`), the value each reconstruction was ranked by, in the order of `scores`: the
    /// cutoff applies to it instead of the score. Empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub relative_keys: Vec<f64>,
    /// Reconstructions kept by the filter.
    pub kept: usize,
    /// Images written.
    pub images: usize,
    /// Relative-depth pairs written.
    pub point_pairs: usize,
    /// Milliseconds per stage.
    pub timings_ms: StageTimings,
}

/// One line of `records.jsonl`: the provenance of one written image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageRecord {
    /// As written in `index.csv` (relative to the dataset folder).
    pub image_path: String,
    /// The annotation, as written in `index.csv`.
    pub annotation_path: String,
    /// The input path as given.
    pub video: String,
    /// The video's id (its folder name).
    pub video_id: String,
    /// 0-based index of the decoded frame in the video.
    pub frame: usize,
    /// The other frame of the reconstruction the pairs come from.
    pub paired_frame: usize,
    /// The QANet score of the reconstruction.
    pub score: f64,
    /// Its focal length, pixels.
    pub focal_px: f64,
    /// Whether the focal length was observable.
    pub focal_observable: bool,
    /// Matches of the pair.
    pub num_matches: usize,
    /// Reconstructed points (the inliers).
    pub num_inliers: usize,
    /// Relative-depth pairs in the annotation.
    pub num_pairs: usize,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Milliseconds per stage of the pair.
    pub timings_ms: PairTimings,
    /// SHA-256 of the annotation file.
    pub annotation_sha256: String,
    /// The depthmine version that wrote it.
    pub depthmine_version: String,
    /// SHA-256 of the QANet model.
    pub model_sha256: String,
}

/// `manifests/<video_id>.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VideoManifest {
    /// The input as given.
    pub input: String,
    /// Its video id.
    pub video_id: String,
    /// Done or failed.
    pub status: VideoStatus,
    /// Why a video failed, or why a processed one gave no image.
    pub reason: Option<String>,
    /// What went wrong without stopping the video (a decode error part-way through the video,
    /// SIFT failing on a frame): absent when nothing did.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// Counts and times per stage.
    pub stats: VideoStats,
    /// The images written, by frame.
    pub images: Vec<ImageRecord>,
}

/// The keep rule of a reconstruction's score: at least τ (if any) and at least its relative
/// cutoff (if any; `mine --keep-top-fraction`).
pub fn passes_keep_rule(score: f64, tau: Option<f64>, relative_cutoff: Option<f64>) -> bool {
    tau.is_none_or(|t| score >= t) && relative_cutoff.is_none_or(|c| score >= c)
}

impl VideoStats {
    /// Whether reconstruction `i` (in the order of `scores`) was kept under τ and its relative
    /// cutoff, if the video had one.
    pub fn reconstruction_kept(&self, i: usize, tau: Option<f64>) -> bool {
        let score = self.scores[i];
        let key = self.relative_keys.get(i).copied().unwrap_or(score);
        passes_keep_rule(score, tau, None) && passes_keep_rule(key, None, self.relative_cutoffs.get(i).copied())
    }
}

impl VideoManifest {
    /// An empty manifest of a video about to be processed.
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

    /// This manifest marked failed, with the reason.
    pub fn failed(mut self, reason: impl Into<String>) -> Self {
        self.mark_failed(reason);
        self
    }

    /// Marks this manifest failed, with the reason.
    pub fn mark_failed(&mut self, reason: impl Into<String>) {
        self.status = VideoStatus::Failed;
        self.reason = Some(reason.into());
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
