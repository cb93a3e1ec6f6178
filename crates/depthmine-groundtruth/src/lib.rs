//! # depthmine-groundtruth
//!
//! Ground truth for depthmine: one [`RgbdSequence`] interface over the RGB-D
//! layouts (TUM, 7-Scenes/3DMatch, Middlebury, FlyingThings3D and the small
//! layout of `shared/data/rgbd/*`), PFM and 16-bit depth I/O, poses and
//! intrinsics, the reprojection check of depth against poses, and the GT
//! quality of a reconstruction (docs/architecture.md §5). Every error names the file.

#![warn(missing_docs)]

mod depth_map;
mod error;
mod flyingthings;
mod gt_quality;
mod intrinsics;
mod middlebury;
mod pair_layout;
mod pfm;
mod pose;
mod rgbd;
mod seven_scenes;
mod shared_data;
mod simple_layout;
mod tum;

pub use depth_map::{read_depth_u16, DepthMap};
pub use error::GroundTruthError;
pub use flyingthings::FlyingThingsSequence;
pub use gt_quality::{gt_quality, ordinal_agreement, GtQuality, OrdinalAgreement};
pub use intrinsics::PinholeIntrinsics;
pub use middlebury::{read_calib, MiddleburyCalib, MiddleburySequence};
pub use pair_layout::PairSequence;
pub use pfm::{parse_pfm, read_pfm, write_pfm, PfmError, PfmImage};
pub use pose::{parse_pose_lines, read_pose_lines, rotation_from_matrix, world_from_cam_from_tum_line, PoseParseError};
pub use rgbd::{reprojection_check, ReprojectionCheck, RgbdFrame, RgbdSequence};
pub use seven_scenes::{parse_pose_matrix, SevenScenesSequence};
pub use shared_data::locate_shared_data;
pub use simple_layout::SimpleSequence;
pub use tum::{parse_trajectory, TumSequence};
