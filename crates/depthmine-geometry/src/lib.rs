//! # depthmine-geometry
//!
//! Two-view structure from motion as the paper "Learning Single-Image Depth
//! from Videos using Quality Assessment Networks" (CVPR 2019, §3.1) does it,
//! with every open choice fixed in docs/architecture.md §4–§5:
//!
//! ```text
//! matches ─► fundamental (LO-RANSAC: 7-pt minimal, 8-pt LO, Sampson px)
//!         ─► zero outliers (subset: fixed-point inlier set │ strict: all or nothing)
//!         ─► focal search (64-value grid over 20°–120° HFOV + golden section; E = KᵀFK)
//!         ─► cam2_from_cam1 (cheirality) ─► (f, R, t) refined on the Sampson distances near F
//!         ─► triangulation ─► Reconstruction
//! ```
//!
//! ```
//! use depthmine_geometry::{reconstruct_two_view, TwoViewOptions, synthetic::{SceneOptions, SyntheticScene}};
//! let scene = SyntheticScene::generate(SceneOptions { num_matches: 300, seed: 1, ..Default::default() });
//! let recon = reconstruct_two_view(&scene.matches, scene.options.size, &TwoViewOptions::default()).unwrap();
//! assert!((recon.focal_px / scene.focal_px - 1.0).abs() < 1e-3);
//! ```

#![warn(missing_docs)]

mod depth_order;
mod error;
mod essential;
mod focal_search;
pub mod fundamental;
mod matches_file;
mod pose_refinement;
mod ransac;
mod record;
mod report;
pub mod synthetic;
mod triangulation;
mod two_view;
mod types;

pub use depth_order::DepthOrderRule;
pub use focal_search::{FocalObservability, FocalSample, FocalSearchOptions};
pub use fundamental::{estimate_fundamental, FundamentalEstimate, FundamentalOptions, MinimalSolver, OutlierPolicy};
pub use matches_file::{MatchesFile, MatchesFileError, IMAGE_MARGIN_PX, MIN_MATCHES};
pub use pose_refinement::PoseRefinementOptions;
pub use ransac::{RansacError, RansacOptions};
pub use report::{ObservabilityReport, PointReport, PoseReport, TwoViewReport};
pub use two_view::{
    reconstruct_from_fundamental, reconstruct_two_view, validate_input, InputError, ReconstructedPoint, Reconstruction,
    Rejection, TwoViewError, TwoViewOptions, TwoViewTimings,
};
pub use types::{angle_between_rad, rotation_angle_between_rad, ImageSize, Match, RigidTransform};
