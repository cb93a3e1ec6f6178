//! The manifest types live in `depthmine-dataset` (readers need them without the miner); what
//! only the miner needs is here.

pub use depthmine_dataset::manifest::{
    FramePair, ImageRecord, PairTimings, ShotRange, StageTimings, VideoManifest, VideoStats, VideoStatus,
};
use depthmine_geometry::ReconstructionRecord;

/// The stages a reconstruction record carries (scoring is timed later, per batch).
pub fn pair_timings(record: &ReconstructionRecord) -> PairTimings {
    PairTimings {
        features: record.timings_ms.features,
        matching: record.timings_ms.matching,
        two_view: record.timings_ms.two_view.total_ms,
        scoring: 0.0,
    }
}
