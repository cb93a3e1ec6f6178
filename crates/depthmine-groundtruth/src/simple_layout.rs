//! The small RGB-D layout of `shared/data/rgbd/*`: `color/N.png`, `depth/N.{png,pgm}`
//! (uint16) and `pose.txt` whose line N is frame N (1-based), camera-to-world.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::depth_map::{read_depth_u16, DepthMap};
use crate::error::GroundTruthError;
use crate::intrinsics::PinholeIntrinsics;
use crate::pose::read_pose_lines;

/// A sequence in the simple layout.
#[derive(Debug, Clone)]
pub struct SimpleSequence {
    pub root: PathBuf,
    pub intrinsics: PinholeIntrinsics,
    /// Metres per depth unit (0.001 for NYU's millimetres, 1/5000 for ICL-NUIM).
    pub metres_per_unit: f32,
    /// Frame numbers present, ascending.
    pub frames: Vec<u32>,
    world_from_cam: Vec<Isometry3<f64>>,
}

/// One frame's ground truth.
#[derive(Debug, Clone)]
pub struct SimpleFrame {
    pub number: u32,
    pub color_path: PathBuf,
    pub depth: DepthMap,
    pub world_from_cam: Isometry3<f64>,
}

impl SimpleSequence {
    /// Opens `root`, listing `color/N.*` and reading `pose.txt`.
    pub fn open(root: &Path, intrinsics: PinholeIntrinsics, metres_per_unit: f32) -> Result<Self, GroundTruthError> {
        let color_dir = root.join("color");
        let entries = std::fs::read_dir(&color_dir).map_err(|e| GroundTruthError::io(&color_dir, e))?;
        let mut frames: Vec<u32> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                e.path()
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .and_then(|s| s.parse().ok())
            })
            .collect();
        frames.sort_unstable();
        if frames.is_empty() {
            return Err(GroundTruthError::format(&color_dir, "no numbered frames"));
        }
        let pose_path = root.join("pose.txt");
        let world_from_cam = read_pose_lines(&pose_path)?;
        if let Some(&last) = frames.last() {
            if last as usize > world_from_cam.len() || frames[0] == 0 {
                return Err(GroundTruthError::format(
                    &pose_path,
                    format!("{} poses for frames {}..={}", world_from_cam.len(), frames[0], last),
                ));
            }
        }
        Ok(Self {
            root: root.to_path_buf(),
            intrinsics,
            metres_per_unit,
            frames,
            world_from_cam,
        })
    }

    fn find(&self, dir: &str, number: u32) -> Result<PathBuf, GroundTruthError> {
        ["png", "pgm", "jpg"]
            .iter()
            .map(|ext| self.root.join(dir).join(format!("{number}.{ext}")))
            .find(|p| p.exists())
            .ok_or_else(|| GroundTruthError::format(self.root.join(dir), format!("frame {number} is missing")))
    }

    /// Loads frame `number` (1-based).
    pub fn frame(&self, number: u32) -> Result<SimpleFrame, GroundTruthError> {
        let color_path = self.find("color", number)?;
        let depth = read_depth_u16(&self.find("depth", number)?, self.metres_per_unit, &[])?;
        let world_from_cam = *self
            .world_from_cam
            .get((number as usize).wrapping_sub(1))
            .ok_or_else(|| {
                GroundTruthError::format(self.root.join("pose.txt"), format!("no pose for frame {number}"))
            })?;
        Ok(SimpleFrame {
            number,
            color_path,
            depth,
            world_from_cam,
        })
    }
}
