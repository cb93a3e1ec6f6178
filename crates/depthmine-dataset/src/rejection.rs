//! Why a planned frame pair gave no reconstruction: one enum whose stable codes are the keys
//! of a manifest's `rejections`, the report's table and the CLI's summary.

use serde::{Deserialize, Serialize};

/// A pair's rejection, by stable code (`snake_case` in JSON). Declared in the alphabetical
/// order of the codes, so a map keyed by it serialises in the same order as by its code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PairRejection {
    /// SIFT failed on one of the two frames.
    FeaturesFailed,
    /// The focal-length search found no focal with a valid pose.
    FocalSearchFailed,
    /// A frame of the pair was not decoded (the stream ended early or broke).
    FrameUnavailable,
    /// The matches or options were invalid for the two-view engine.
    InvalidInput,
    /// The pre-screen measured less image motion than `--min-flow-px` (the camera barely
    /// moved), so SIFT was not spent on the pair.
    LittleMotion,
    /// Matching the two frames' descriptors failed.
    MatchingFailed,
    /// `--reconstructions`: the file has no record of this pair.
    NotInRecords,
    /// No outlier-free inlier set (the zero-outlier rule).
    OutliersPresent,
    /// Too few points in front of both cameras.
    PointsBehindCameras,
    /// RANSAC found no fundamental matrix.
    RansacFailed,
    /// `--reconstructions`: the record's image size is not the frames' size.
    RecordsSizeMismatch,
    /// Too few inliers of F.
    TooFewInliers,
    /// Too few matches between the frames.
    TooFewMatches,
}

impl PairRejection {
    /// Every rejection, in code order.
    pub const ALL: [PairRejection; 13] = [
        Self::FeaturesFailed,
        Self::FocalSearchFailed,
        Self::FrameUnavailable,
        Self::InvalidInput,
        Self::LittleMotion,
        Self::MatchingFailed,
        Self::NotInRecords,
        Self::OutliersPresent,
        Self::PointsBehindCameras,
        Self::RansacFailed,
        Self::RecordsSizeMismatch,
        Self::TooFewInliers,
        Self::TooFewMatches,
    ];

    /// The stable machine-readable code (the JSON key).
    pub fn code(self) -> &'static str {
        match self {
            Self::FeaturesFailed => "features_failed",
            Self::FocalSearchFailed => "focal_search_failed",
            Self::FrameUnavailable => "frame_unavailable",
            Self::InvalidInput => "invalid_input",
            Self::LittleMotion => "little_motion",
            Self::MatchingFailed => "matching_failed",
            Self::NotInRecords => "not_in_records",
            Self::OutliersPresent => "outliers_present",
            Self::PointsBehindCameras => "points_behind_cameras",
            Self::RansacFailed => "ransac_failed",
            Self::RecordsSizeMismatch => "records_size_mismatch",
            Self::TooFewInliers => "too_few_inliers",
            Self::TooFewMatches => "too_few_matches",
        }
    }

    /// The rejection with code `code`, if any.
    pub fn from_code(code: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.code() == code)
    }

    /// What it means, for people (the report and the CLI).
    pub fn description(self) -> &'static str {
        match self {
            Self::FeaturesFailed => "SIFT failed on a frame",
            Self::FocalSearchFailed => "no focal length gave a valid pose",
            Self::FrameUnavailable => "a frame was not decoded",
            Self::InvalidInput => "invalid matches or options",
            Self::LittleMotion => "the camera barely moved (pre-screen, before SIFT)",
            Self::MatchingFailed => "matching failed",
            Self::NotInRecords => "no record of the pair in --reconstructions",
            Self::OutliersPresent => "no outlier-free inlier set",
            Self::PointsBehindCameras => "too many points behind the cameras",
            Self::RansacFailed => "no fundamental matrix",
            Self::RecordsSizeMismatch => "the record's image size is not the frames'",
            Self::TooFewInliers => "too few inliers",
            Self::TooFewMatches => "too few matches",
        }
    }
}

impl std::fmt::Display for PairRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.code())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_sorted_unique_and_match_serde() {
        let codes: Vec<&str> = PairRejection::ALL.iter().map(|r| r.code()).collect();
        let mut sorted = codes.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(codes, sorted, "declared in code order, no duplicates");
        for r in PairRejection::ALL {
            assert_eq!(serde_json::to_string(&r).expect("json"), format!("\"{}\"", r.code()));
            assert_eq!(PairRejection::from_code(r.code()), Some(r));
        }
        let mut map = std::collections::BTreeMap::new();
        map.insert(PairRejection::TooFewMatches, 2);
        map.insert(PairRejection::FeaturesFailed, 1);
        assert_eq!(
            serde_json::to_string(&map).expect("json"),
            r#"{"features_failed":1,"too_few_matches":2}"#
        );
        let back: std::collections::BTreeMap<PairRejection, usize> =
            serde_json::from_str(r#"{"too_few_matches":2}"#).expect("parse");
        assert_eq!(back[&PairRejection::TooFewMatches], 2);
        assert!(serde_json::from_str::<std::collections::BTreeMap<PairRejection, usize>>(r#"{"nope":1}"#).is_err());
    }
}
