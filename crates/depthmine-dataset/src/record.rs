//! The JSON record of one reconstruction, as training sets (`qanet build-set`) and the miner
//! write it: enough to recompute every QANet cue and, with the depth maps, the GT quality.
//! Written by the SfM side (`depthmine-geometry`'s `Reconstruction::to_record`), read by QANet,
//! the miner's `--reconstructions` and the benchmarks.

use serde::{Deserialize, Serialize};

/// Wall-clock time of each two-view stage, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TwoViewTimings {
    /// Fundamental matrix with its outlier-free inlier set.
    pub fundamental_ms: f64,
    /// Focal-length grid search, pose and the (f, R, t) refinement.
    pub focal_search_ms: f64,
    /// Triangulation and point errors.
    pub triangulation_ms: f64,
    /// The whole two-view step.
    pub total_ms: f64,
}

/// One reconstructed point: where it is in both images, its depths and cues.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointRecord {
    /// x in image 1, pixels.
    pub x1: f64,
    /// y in image 1, pixels.
    pub y1: f64,
    /// x in image 2, pixels.
    pub x2: f64,
    /// y in image 2, pixels.
    pub y2: f64,
    /// Reconstructed depths (units of the baseline); `null` for a point behind a camera.
    pub depth1: Option<f64>,
    /// See `depth1`.
    pub depth2: Option<f64>,
    /// Sampson distance under the final F, pixels.
    pub sampson_px: f64,
    /// Triangulation angle, degrees.
    pub tri_angle_deg: f64,
}

/// GT quality of a reconstruction: the share of point pairs whose depth order agrees with the GT.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GtQualityRecord {
    /// In view 1.
    pub q1: f64,
    /// In view 2.
    pub q2: f64,
    /// The mean of the two.
    pub mean: f64,
    /// The same share among the pairs the miner could write (reconstructed depths ordered by
    /// its relative-depth rule: the 2 % margin and the triangulation-uncertainty test), mean of
    /// the two views: what the mining GT test measures on written pairs. Absent in records
    /// made before it existed, and when a view has no such pair with distinct GT depths.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ordered_pairs: Option<f64>,
}

/// One two-view reconstruction of a frame pair: every QANet cue, and the GT quality when known.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReconstructionRecord {
    /// The sequence (a video id, an input path or an RGB-D sequence name).
    pub sequence: String,
    /// The layout's own frame numbers.
    pub frames: [u32; 2],
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The estimated focal length, pixels.
    pub focal_px: f64,
    /// Whether the focal search pinned the focal length.
    pub focal_observable: bool,
    /// Mean reprojection error over both views, pixels.
    pub mean_reproj_error_px: f64,
    /// Matches the reconstruction was made from.
    pub num_matches: usize,
    /// The reconstructed points (the outlier-free inliers).
    pub points: Vec<PointRecord>,
    /// Against the GT depth maps, when the frames have them.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub gt_quality: Option<GtQualityRecord>,
    /// The synthetic scenario, for sets made by `depthmine synth`.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub scenario: Option<String>,
    /// Milliseconds per stage.
    pub timings_ms: TimingsRecord,
}

/// Milliseconds per stage of one reconstruction.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TimingsRecord {
    /// SIFT of both frames.
    pub features: f64,
    /// Descriptor matching.
    pub matching: f64,
    /// The two-view stages.
    pub two_view: TwoViewTimings,
}

/// A line of a records file that is not a reconstruction record.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct RecordsLineError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong with it.
    pub message: String,
}

impl ReconstructionRecord {
    /// Why QANet cannot score this record ("has no points", "has non-finite cues"), or `None`.
    pub fn cue_problem(&self) -> Option<&'static str> {
        if self.points.is_empty() {
            return Some("has no points");
        }
        let finite = self.focal_px.is_finite()
            && self.mean_reproj_error_px.is_finite()
            && self.points.iter().all(|p| {
                [p.x1, p.y1, p.x2, p.y2, p.sampson_px, p.tri_angle_deg]
                    .iter()
                    .all(|v| v.is_finite())
            });
        (!finite).then_some("has non-finite cues")
    }
}

/// Parses a JSON-lines file of records (blank lines skipped), with each record's line number;
/// the first bad line is an error naming it.
pub fn parse_records_jsonl(bytes: &[u8]) -> Result<Vec<(usize, ReconstructionRecord)>, RecordsLineError> {
    let text = std::str::from_utf8(bytes).map_err(|e| RecordsLineError {
        line: bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count() + 1,
        message: "not UTF-8 text".into(),
    })?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let record = serde_json::from_str(line).map_err(|e| RecordsLineError {
            line: k + 1,
            message: format!("not a reconstruction record: {e}"),
        })?;
        out.push((k + 1, record));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unscorable_records_say_why() {
        let line = r#"{"sequence":"s","frames":[0,1],"width":4,"height":4,"focal_px":4.0,"focal_observable":true,"mean_reproj_error_px":0.1,"num_matches":1,"points":[{"x1":0.0,"y1":0.0,"x2":1.0,"y2":0.0,"depth1":1.0,"depth2":1.0,"sampson_px":0.1,"tri_angle_deg":1.0}],"timings_ms":{"features":0.0,"matching":0.0,"two_view":{"fundamental_ms":0.0,"focal_search_ms":0.0,"triangulation_ms":0.0,"total_ms":0.0}}}"#;
        let mut r: ReconstructionRecord = serde_json::from_str(line).expect("record");
        assert_eq!(r.cue_problem(), None);
        r.points[0].sampson_px = f64::NAN;
        assert_eq!(r.cue_problem(), Some("has non-finite cues"));
        r.points.clear();
        assert_eq!(r.cue_problem(), Some("has no points"));
    }
}
