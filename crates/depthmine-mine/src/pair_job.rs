//! One planned pair: its reconstruction from the held frames' features (or from an external
//! records file), or the reason it has none.

use std::sync::Arc;

use depthmine_dataset::manifest::PairTimings;
use depthmine_dataset::{seed, PairRejection, ReconstructionRecord};
use depthmine_geometry::{Match, Reconstruction, Rejection, TwoViewError};
use depthmine_pipeline::{reconstruct_features, PairReconstruction};

use crate::external::InputRecords;
use crate::frame_window::FrameWindow;
use crate::options::MineOptions;
use crate::plan::FramePair;

/// What every pair of one video shares.
#[derive(Clone, Copy)]
pub struct PairContext<'a> {
    /// Its video id (the records' sequence name for depthmine's own reconstructions).
    pub video_id: &'a str,
    /// The video's seed ([`seed::video_seed`]).
    pub video_seed: u64,
    /// The run's options.
    pub options: &'a MineOptions,
    /// Where reconstructions come from: this input's external records, resolved once per video
    /// ([`Reconstructor::Records`]), or `None` for depthmine's own two-view step.
    pub records: Option<&'a InputRecords<'a>>,
    /// Whether kept reconstructions carry their geometry (for COLMAP models).
    pub keep_geometry: bool,
}

/// The geometry of a kept reconstruction, held only when the run keeps COLMAP models
/// ([`crate::Miner::keep_reconstructions`]).
#[derive(Debug)]
pub struct PairGeometry {
    /// Pose, focal length, 3D points.
    pub reconstruction: Reconstruction,
    /// The matches its points index into.
    pub matches: Vec<Match>,
}

/// A pair's reconstruction, or why it has none.
pub enum PairOutcome {
    /// No reconstruction.
    Rejected(PairRejection),
    /// A reconstruction, with the stage times it took (and its geometry when kept).
    Reconstructed {
        /// What QANet scores.
        record: Box<ReconstructionRecord>,
        /// Stage times.
        timings: PairTimings,
        /// The geometry, for a COLMAP model (`None` unless asked for, and for external records).
        geometry: Option<Arc<PairGeometry>>,
    },
}

/// The stages a reconstruction record carries (scoring is timed later, per batch).
pub fn pair_timings(record: &ReconstructionRecord) -> PairTimings {
    PairTimings {
        features: record.timings_ms.features,
        matching: record.timings_ms.matching,
        two_view: record.timings_ms.two_view.total_ms,
        scoring: 0.0,
    }
}

/// The manifest's code of a two-view rejection.
pub fn rejection_of(why: &Rejection) -> PairRejection {
    match why {
        Rejection::TooFewMatches { .. } => PairRejection::TooFewMatches,
        Rejection::RansacFailed { .. } => PairRejection::RansacFailed,
        Rejection::TooFewInliers { .. } => PairRejection::TooFewInliers,
        Rejection::OutliersPresent { .. } => PairRejection::OutliersPresent,
        Rejection::FocalSearchFailed => PairRejection::FocalSearchFailed,
        Rejection::PointsBehindCameras { .. } => PairRejection::PointsBehindCameras,
    }
}

/// A pair's record from an external file, checked against the frames it must describe.
fn external_pair(pair: FramePair, window: &FrameWindow, records: &InputRecords) -> PairOutcome {
    let Some(record) = records.get(pair.first, pair.second) else {
        return PairOutcome::Rejected(PairRejection::NotInRecords);
    };
    let size = window.get(pair.first).map(|h| h.frame.size);
    if size.is_none_or(|s| (s.width, s.height) != (record.width, record.height)) {
        return PairOutcome::Rejected(PairRejection::RecordsSizeMismatch);
    }
    PairOutcome::Reconstructed {
        record: Box::new(record.clone()),
        timings: pair_timings(record),
        geometry: None,
    }
}

/// Reconstructs `pair` from the frames in `window`.
pub fn reconstruct_pair(pair: FramePair, window: &FrameWindow, context: &PairContext) -> PairOutcome {
    let (Some(a), Some(b)) = (window.get(pair.first), window.get(pair.second)) else {
        return PairOutcome::Rejected(PairRejection::FrameUnavailable);
    };
    if let Some(records) = context.records {
        return external_pair(pair, window, records);
    }
    let (Some(fa), Some(fb)) = (&a.features, &b.features) else {
        return PairOutcome::Rejected(PairRejection::FeaturesFailed);
    };
    let options = context.options;
    let outcome = reconstruct_features(
        fa,
        fb,
        context.video_id.to_string(),
        [pair.first as u32, pair.second as u32],
        &options.matching,
        &options
            .two_view
            .with_seed(seed::pair_seed(context.video_seed, pair.first, pair.second)),
        options.pairs.min_matches,
    );
    match outcome {
        Err(_) => PairOutcome::Rejected(PairRejection::MatchingFailed),
        Ok(Ok(PairReconstruction {
            mut record,
            reconstruction,
            matches,
        })) => {
            record.timings_ms.features = a.features_ms + b.features_ms;
            let timings = pair_timings(&record);
            let geometry = context.keep_geometry.then(|| {
                Arc::new(PairGeometry {
                    reconstruction,
                    matches,
                })
            });
            PairOutcome::Reconstructed {
                record: Box::new(record),
                timings,
                geometry,
            }
        }
        Ok(Err(TwoViewError::Rejected(why))) => PairOutcome::Rejected(rejection_of(&why)),
        Ok(Err(TwoViewError::Input(_))) => PairOutcome::Rejected(PairRejection::InvalidInput),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_view_rejections_keep_their_codes() {
        let all = [
            Rejection::TooFewMatches { found: 1, required: 2 },
            Rejection::RansacFailed { trials: 1 },
            Rejection::TooFewInliers { found: 1, required: 2 },
            Rejection::OutliersPresent { outliers: 1, total: 2 },
            Rejection::FocalSearchFailed,
            Rejection::PointsBehindCameras { found: 1, required: 2 },
        ];
        for r in all {
            assert_eq!(rejection_of(&r).code(), r.code());
        }
    }
}
