//! # depthmine-qanet
//!
//! Evaluation of reconstruction rankings (paper §4.1, DESIGN.md §7):
//!
//! ```text
//! records (GT quality) × scores ─► quality-ranking curve (mean GT quality of the top n %, n = 1..100)
//!                              ─► AUC, top-10/20 %, share of the random→upper-bound gap
//! ```
//!
//! with the upper bound (ranked by GT), random (the overall mean) and the hand-made
//! rankings every learned ranking must beat.

pub mod baselines;
pub mod ranking;

pub use baselines::{baseline_scores, Baseline};
pub use ranking::{evaluate_ranking, ranking_curve, RankingReport};
