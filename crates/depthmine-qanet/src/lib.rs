//! # depthmine-qanet
//!
//! The Quality Assessment Network and its evaluation (paper §3.2, §4.1; docs/architecture.md §5):
//!
//! ```text
//! ReconstructionRecord ─► cues (canonical point order, logs) ─► standardise ─► QANet (burn) ─► score
//! records × scores ─► quality-ranking curve ─► AUC, top-10/20 %, share of the random→upper gap
//! ```
//!
//! with the upper bound (ranked by GT), random (the overall mean) and the hand-made
//! rankings a learned one must beat.

#![warn(missing_docs)]

mod baselines;
mod bootstrap;
mod calibration;
mod consistency;
mod cpu_score;
mod cues;
mod model;
pub mod model_file;
mod ranking;
mod shipped;
#[cfg(test)]
mod test_records;
mod train;

pub use baselines::{baseline_scores, evaluate_baselines, Baseline};
pub use bootstrap::{bootstrap_gap_shares, BootstrapOptions, GapShareInterval};
pub use burn::tensor::Device;
pub use calibration::IsotonicCalibration;
pub use consistency::{
    cross_reconstruction_consistency, fused_rank_keys, mean_ranks, spearman, Consistency, ConsistencyAccumulator,
    ConsistencyOptions,
};
pub use cpu_score::{CpuQaNet, DenseLayer};
pub use cues::{Ablation, RecordCues, Standardization, DEPTH_CUE_LIMIT, MAX_POINTS, PAPER_POINT_DIM, POINT_DIM};
pub use model::{point_widths, Batch, QaNet};
pub use model_file::{LoadedModel, ModelFileError};
pub use ranking::{choose_threshold, evaluate_ranking, ranking_curve, RankingReport, ThresholdChoice};
pub use shipped::shipped_model;
pub use train::{
    score, train, train_grouped, train_with_pseudo, EpochReport, PseudoExample, ReadBackError, TrainOptions, Trained,
};

/// The CPU device QANet trains and scores on by default (burn's `flex` backend).
pub fn default_device(autodiff: bool) -> burn::tensor::Device {
    let d = burn::tensor::Device::flex();
    if autodiff {
        d.autodiff()
    } else {
        d
    }
}
