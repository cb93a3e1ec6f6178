//! Two-frame RGB-D folders: `img_prev.png`, `img_curr.png` with `dep_prev.png`,
//! `dep_curr.png` and optional `pose_prev.txt`, `pose_curr.txt` (one TUM pose line each,
//! `tx ty tz qx qy qz qw`, camera-to-world), as in `shared/data/rgbd/tum_pairs_2/case_N`; or
//! `rgb_1.png`, `rgb_2.png` with `depth_1.png`, `depth_2.png` and no poses, as in
//! `tum_fr2_pair`. Depth in 1/5000 m (TUM's unit). Frames 1 (earlier) and 2. Intrinsics come
//! from the caller, else from a `kinect_params.txt` (a 3×3 K, row-major) in the folder or its
//! parent.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::depth_map::read_depth_u16;
use crate::error::GroundTruthError;
use crate::intrinsics::PinholeIntrinsics;
use crate::pose::parse_pose_lines;
use crate::rgbd::{RgbdFrame, RgbdSequence};
use crate::tum::TUM_METRES_PER_UNIT;

/// The file names of one frame: colour, depth and (optional) pose.
struct FrameFiles {
    color: PathBuf,
    depth: PathBuf,
    pose: Option<PathBuf>,
}

/// A two-frame RGB-D folder.
#[derive(Debug, Clone)]
pub struct PairSequence {
    /// The folder.
    pub root: PathBuf,
    /// The intrinsics used.
    pub intrinsics: PinholeIntrinsics,
    frames: [(PathBuf, PathBuf, Option<Isometry3<f64>>); 2],
}

fn files(root: &Path, k: usize) -> Option<FrameFiles> {
    let (prev_curr, number) = (["prev", "curr"][k], k + 1);
    let named = FrameFiles {
        color: root.join(format!("img_{prev_curr}.png")),
        depth: root.join(format!("dep_{prev_curr}.png")),
        pose: Some(root.join(format!("pose_{prev_curr}.txt"))),
    };
    let numbered = FrameFiles {
        color: root.join(format!("rgb_{number}.png")),
        depth: root.join(format!("depth_{number}.png")),
        pose: None,
    };
    [named, numbered]
        .into_iter()
        .find(|f| f.color.is_file() && f.depth.is_file())
}

/// `kinect_params.txt`: a 3×3 camera matrix, row-major, whitespace-separated.
fn read_camera_matrix(path: &Path) -> Result<PinholeIntrinsics, GroundTruthError> {
    match crate::seven_scenes::read_numbers(path)?.as_slice() {
        [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0] => Ok(PinholeIntrinsics::new(*fx, *fy, *cx, *cy)),
        _ => Err(GroundTruthError::format(
            path,
            "not a pinhole camera matrix [fx 0 cx; 0 fy cy; 0 0 1]",
        )),
    }
}

impl PairSequence {
    /// Opens a two-frame folder; `intrinsics` overrides a `kinect_params.txt`.
    pub fn open(root: &Path, intrinsics: Option<PinholeIntrinsics>) -> Result<Self, GroundTruthError> {
        let mut frames = Vec::with_capacity(2);
        for k in 0..2 {
            let f = files(root, k).ok_or_else(|| {
                GroundTruthError::format(
                    root,
                    "neither img_{prev,curr}.png + dep_*.png nor rgb_{1,2}.png + depth_*.png",
                )
            })?;
            let pose = match f.pose.filter(|p| p.is_file()) {
                Some(p) => {
                    let text = std::fs::read_to_string(&p).map_err(|e| GroundTruthError::io(&p, e))?;
                    let poses = parse_pose_lines(&text).map_err(|m| GroundTruthError::format(&p, m))?;
                    match poses.as_slice() {
                        [pose] => Some(*pose),
                        _ => {
                            return Err(GroundTruthError::format(
                                &p,
                                format!("{} poses, one expected", poses.len()),
                            ))
                        }
                    }
                }
                None => None,
            };
            frames.push((f.color, f.depth, pose));
        }
        let intrinsics = match intrinsics {
            Some(k) => k,
            None => {
                let candidates = [root.join("kinect_params.txt"), root.join("../kinect_params.txt")];
                let path = candidates.iter().find(|p| p.is_file()).ok_or_else(|| {
                    GroundTruthError::format(root.join("kinect_params.txt"), "missing, and no intrinsics were given")
                })?;
                read_camera_matrix(path)?
            }
        };
        let frames: [_; 2] = frames
            .try_into()
            .map_err(|_| GroundTruthError::format(root, "two frames expected"))?;
        Ok(Self {
            root: root.to_path_buf(),
            intrinsics,
            frames,
        })
    }
}

impl RgbdSequence for PairSequence {
    fn name(&self) -> String {
        crate::rgbd::folder_name(&self.root)
    }

    fn frame_ids(&self) -> Vec<u32> {
        vec![1, 2]
    }

    fn load(&self, id: u32) -> Result<RgbdFrame, GroundTruthError> {
        let (color, depth_path, pose) = self
            .frames
            .get((id as usize).wrapping_sub(1))
            .ok_or_else(|| GroundTruthError::format(&self.root, format!("no frame {id} (frames are 1 and 2)")))?;
        let depth = read_depth_u16(depth_path, TUM_METRES_PER_UNIT, &[])?;
        crate::rgbd::check_same_size(color, depth_path, &depth)?;
        Ok(RgbdFrame {
            id,
            color_path: color.clone(),
            depth,
            intrinsics: self.intrinsics,
            world_from_cam: *pose,
            moving_mask: None,
        })
    }
}
