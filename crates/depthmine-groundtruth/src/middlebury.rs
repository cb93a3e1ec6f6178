//! Middlebury stereo: `im0.png`, `im1.png`, `disp0.pfm` (and optional `disp1.pfm`), optional
//! `calib.txt` (`cam0=[f 0 cx; 0 f cy; 0 0 1]`, `cam1=…`, `doffs`, `baseline` in mm).
//! Depth = baseline·f / (d + doffs) in metres; frame 0 is the left camera at the origin,
//! frame 1 the right camera `baseline` to its right. Without `calib.txt` (Cones) depth is
//! 1/d: only its order is meaningful, and there are no metric poses.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use crate::depth_map::depth_from_disparity;
use crate::error::GroundTruthError;
use crate::intrinsics::PinholeIntrinsics;
use crate::pfm::read_pfm;
use crate::rgbd::{RgbdFrame, RgbdSequence};

/// A Middlebury `calib.txt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MiddleburyCalib {
    /// The left camera.
    pub cam0: PinholeIntrinsics,
    /// The right camera.
    pub cam1: PinholeIntrinsics,
    /// Disparity offset between the two principal points, pixels.
    pub doffs: f64,
    /// Baseline, millimetres.
    pub baseline_mm: f64,
}

/// Parses `calib.txt`.
pub fn read_calib(path: &Path) -> Result<MiddleburyCalib, GroundTruthError> {
    let text = std::fs::read_to_string(path).map_err(|e| GroundTruthError::io(path, e))?;
    let value = |key: &str| {
        text.lines()
            .find_map(|l| l.trim().strip_prefix(key)?.strip_prefix('=').map(str::trim))
    };
    let matrix = |key: &str| -> Result<PinholeIntrinsics, GroundTruthError> {
        let v = value(key).ok_or_else(|| GroundTruthError::format(path, format!("no {key}")))?;
        let nums: Vec<f64> = v
            .trim_matches(|c| c == '[' || c == ']')
            .split(|c: char| c == ';' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.parse()
                    .map_err(|_| GroundTruthError::format(path, format!("{key}: not a number: {s:?}")))
            })
            .collect::<Result<_, _>>()?;
        if nums.len() != 9 {
            return Err(GroundTruthError::format(path, format!("{key}: a 3×3 matrix expected")));
        }
        Ok(PinholeIntrinsics::new(nums[0], nums[4], nums[2], nums[5]))
    };
    let number = |key: &str| -> Result<f64, GroundTruthError> {
        value(key)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| GroundTruthError::format(path, format!("no numeric {key}")))
    };
    Ok(MiddleburyCalib {
        cam0: matrix("cam0")?,
        cam1: matrix("cam1")?,
        doffs: number("doffs")?,
        baseline_mm: number("baseline")?,
    })
}

/// A Middlebury stereo pair (im0/im1 with disparities) as a two-frame sequence.
#[derive(Debug, Clone)]
pub struct MiddleburySequence {
    /// The pair's folder.
    pub root: PathBuf,
    /// Its calibration, when `calib.txt` is there.
    pub calib: Option<MiddleburyCalib>,
}

impl MiddleburySequence {
    /// Opens a pair's folder.
    pub fn open(root: &Path) -> Result<Self, GroundTruthError> {
        for f in ["im0.png", "im1.png", "disp0.pfm"] {
            if !root.join(f).exists() {
                return Err(GroundTruthError::format(root.join(f), "missing"));
            }
        }
        let calib_path = root.join("calib.txt");
        let calib = if calib_path.exists() {
            Some(read_calib(&calib_path)?)
        } else {
            None
        };
        Ok(Self {
            root: root.to_path_buf(),
            calib,
        })
    }
}

impl RgbdSequence for MiddleburySequence {
    fn name(&self) -> String {
        crate::rgbd::folder_name(&self.root)
    }

    fn frame_ids(&self) -> Vec<u32> {
        if self.root.join("disp1.pfm").exists() {
            vec![0, 1]
        } else {
            vec![0]
        }
    }

    fn load(&self, id: u32) -> Result<RgbdFrame, GroundTruthError> {
        if id > 1 {
            return Err(GroundTruthError::format(
                &self.root,
                format!("a stereo pair has frames 0 and 1, not {id}"),
            ));
        }
        let disp_path = self.root.join(format!("disp{id}.pfm"));
        let disp = read_pfm(&disp_path)?;
        let (k, f, doffs, baseline_m) = match &self.calib {
            Some(c) => (
                if id == 0 { c.cam0 } else { c.cam1 },
                c.cam0.fx,
                c.doffs,
                c.baseline_mm / 1000.0,
            ),
            None => {
                let (w, h) = (disp.width as f64, disp.height as f64);
                (
                    PinholeIntrinsics::new(1.0, 1.0, (w - 1.0) / 2.0, (h - 1.0) / 2.0),
                    1.0,
                    0.0,
                    1.0,
                )
            }
        };
        let depth = depth_from_disparity(&disp, baseline_m * f, doffs);
        let color_path = self.root.join(format!("im{id}.png"));
        let (w, h) = crate::rgbd::image_size(&color_path)?;
        if (w as usize, h as usize) != (depth.width, depth.height) {
            return Err(GroundTruthError::format(
                &color_path,
                format!("image is {w}×{h}, disparity {}×{}", depth.width, depth.height),
            ));
        }
        let world_from_cam = self.calib.map(|c| {
            let x = if id == 0 { 0.0 } else { c.baseline_mm / 1000.0 };
            Isometry3::from_parts(Translation3::new(x, 0.0, 0.0), UnitQuaternion::identity())
        });
        Ok(RgbdFrame {
            id,
            color_path,
            depth,
            intrinsics: k,
            world_from_cam,
            moving_mask: None,
        })
    }
}
