//! # depthmine-pipeline
//!
//! The library stages wired together, one code path for every caller:
//!
//! ```text
//! RGB-D sequence ─► sampled frame pairs (seeded, gap range) ─► SIFT once per frame
//!               ─► matches ─► two-view reconstruction ─► GT quality ─► ReconstructionRecord
//! ```

#![warn(missing_docs)]

mod ordered_pairs;
mod training_set;

pub use ordered_pairs::{orderable_points, ordered_pair_agreement, OrderablePoint};
pub use training_set::{
    build_training_set, matches_between, reconstruct_features, BuildSetOptions, PairReconstruction, SequenceReport,
    TrainingSet,
};
