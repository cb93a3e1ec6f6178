//! # depthmine-groundtruth
//!
//! Ground truth for depthmine: readers for depth and disparity maps (PFM,
//! 16-bit PNG/PGM), camera poses and intrinsics, and the small RGB-D layout
//! of `shared/data/rgbd/*` (`color/N`, `depth/N`, `pose.txt`). Every error
//! names the file and the problem.

pub mod depth_map;
pub mod error;
pub mod intrinsics;
pub mod pfm;
pub mod pose;
pub mod shared_data;
pub mod simple_layout;

pub use depth_map::{read_depth_u16, DepthMap};
pub use error::GroundTruthError;
pub use intrinsics::PinholeIntrinsics;
pub use pfm::{read_pfm, write_pfm, PfmImage};
pub use pose::{read_pose_lines, world_from_cam_from_tum_line};
pub use shared_data::locate_shared_data;
pub use simple_layout::{SimpleFrame, SimpleSequence};
