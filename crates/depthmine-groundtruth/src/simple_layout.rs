//! The small RGB-D layout of `shared/data/rgbd/*`: `color/N.png`, `depth/N.{png,pgm}`
//! (uint16) and `pose.txt` whose line N is frame N (1-based), camera-to-world,
//! `tx ty tz qx qy qz qw`. Intrinsics and the depth unit come from the caller or from an
//! `intrinsics.txt` sidecar (`fx fy cx cy [metres_per_unit]`).

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::depth_map::read_depth_u16;
use crate::error::GroundTruthError;
use crate::intrinsics::PinholeIntrinsics;
use crate::pose::read_pose_lines;
use crate::rgbd::{RgbdFrame, RgbdSequence};

/// A sequence in the simple layout.
#[derive(Debug, Clone)]
pub struct SimpleSequence {
    /// The sequence folder.
    pub root: PathBuf,
    /// The intrinsics used.
    pub intrinsics: PinholeIntrinsics,
    /// Metres per depth unit (0.001 for NYU's millimetres, 1/5000 for ICL-NUIM).
    pub metres_per_unit: f32,
    frames: Vec<u32>,
    world_from_cam: Vec<Isometry3<f64>>,
}

/// Reads `fx fy cx cy [metres_per_unit]` from a sidecar file.
pub fn read_intrinsics_sidecar(path: &Path) -> Result<(PinholeIntrinsics, Option<f32>), GroundTruthError> {
    let v = crate::seven_scenes::read_numbers(path)?;
    match v.as_slice() {
        [fx, fy, cx, cy] => Ok((PinholeIntrinsics::new(*fx, *fy, *cx, *cy), None)),
        [fx, fy, cx, cy, s] => Ok((PinholeIntrinsics::new(*fx, *fy, *cx, *cy), Some(*s as f32))),
        _ => Err(GroundTruthError::format(
            path,
            format!("{} numbers; expected fx fy cx cy [metres_per_unit]", v.len()),
        )),
    }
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

    /// Opens `root` with intrinsics from `root/intrinsics.txt`.
    pub fn open_with_sidecar(root: &Path, default_metres_per_unit: f32) -> Result<Self, GroundTruthError> {
        let (k, unit) = read_intrinsics_sidecar(&root.join("intrinsics.txt"))?;
        Self::open(root, k, unit.unwrap_or(default_metres_per_unit))
    }

    fn find(&self, dir: &str, number: u32) -> Result<PathBuf, GroundTruthError> {
        ["png", "pgm", "jpg"]
            .iter()
            .map(|ext| self.root.join(dir).join(format!("{number}.{ext}")))
            .find(|p| p.exists())
            .ok_or_else(|| GroundTruthError::format(self.root.join(dir), format!("frame {number} is missing")))
    }
}

impl RgbdSequence for SimpleSequence {
    fn name(&self) -> String {
        crate::rgbd::folder_name(&self.root)
    }

    fn frame_ids(&self) -> Vec<u32> {
        self.frames.clone()
    }

    fn load(&self, id: u32) -> Result<RgbdFrame, GroundTruthError> {
        let color_path = self.find("color", id)?;
        let depth_path = self.find("depth", id)?;
        let depth = read_depth_u16(&depth_path, self.metres_per_unit, &[])?;
        crate::rgbd::check_same_size(&color_path, &depth_path, &depth)?;
        let world_from_cam = *self
            .world_from_cam
            .get((id as usize).wrapping_sub(1))
            .ok_or_else(|| GroundTruthError::format(self.root.join("pose.txt"), format!("no pose for frame {id}")))?;
        Ok(RgbdFrame {
            id,
            color_path,
            depth,
            intrinsics: self.intrinsics,
            world_from_cam: Some(world_from_cam),
            moving_mask: None,
        })
    }
}
