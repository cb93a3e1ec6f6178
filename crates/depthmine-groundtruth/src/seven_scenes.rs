//! 7-Scenes / 3DMatch layout: `frame-XXXXXX.color.{png,jpg}`, `frame-XXXXXX.depth.png`
//! (uint16 millimetres, 0 and 65535 invalid), `frame-XXXXXX.pose.txt` (4×4 camera-to-world,
//! metres) and `camera-intrinsics.txt` (3×3 K, in the folder or its parent as 3DMatch keeps it;
//! 7-Scenes' published 585/585/320/240 if absent).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Matrix4, Translation3};

use crate::depth_map::read_depth_u16;
use crate::error::GroundTruthError;
use crate::intrinsics::PinholeIntrinsics;
use crate::pose::PoseParseError;
use crate::rgbd::{check_same_size, RgbdFrame, RgbdSequence};

/// 7-Scenes' published Kinect intrinsics.
pub const SEVEN_SCENES_INTRINSICS: PinholeIntrinsics = PinholeIntrinsics {
    fx: 585.0,
    fy: 585.0,
    cx: 320.0,
    cy: 240.0,
};

/// A 7-Scenes or 3DMatch sequence (colour, depth in mm, 4×4 camera-to-world poses).
#[derive(Debug, Clone)]
pub struct SevenScenesSequence {
    /// The sequence folder.
    pub root: PathBuf,
    /// The intrinsics used.
    pub intrinsics: PinholeIntrinsics,
    frames: Vec<u32>,
}

/// The whitespace-separated numbers of a small text file (a matrix, intrinsics), naming the file on error.
pub(crate) fn read_numbers(path: &Path) -> Result<Vec<f64>, GroundTruthError> {
    let text = std::fs::read_to_string(path).map_err(|e| GroundTruthError::io(path, e))?;
    parse_numbers(&text).map_err(|m| GroundTruthError::format(path, m))
}

fn parse_numbers(text: &str) -> Result<Vec<f64>, PoseParseError> {
    text.split_whitespace()
        .map(|t| {
            t.parse()
                .map_err(|_| PoseParseError::from(format!("not a number: {t:?}")))
        })
        .collect()
}

/// A rigid transform from the text of a 4×4 matrix (a 7-Scenes / 3DMatch `pose.txt`).
pub fn parse_pose_matrix(text: &str) -> Result<Isometry3<f64>, PoseParseError> {
    let v = parse_numbers(text)?;
    if v.len() != 16 || !v.iter().all(|x| x.is_finite()) {
        return Err(PoseParseError::from(format!(
            "{} numbers; a 4×4 matrix expected",
            v.len()
        )));
    }
    let m = Matrix4::from_row_slice(&v);
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into();
    let rot = crate::pose::rotation_from_matrix(&r)?;
    Ok(Isometry3::from_parts(
        Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        rot,
    ))
}

impl SevenScenesSequence {
    /// Opens a sequence folder.
    pub fn open(root: &Path) -> Result<Self, GroundTruthError> {
        let entries = std::fs::read_dir(root).map_err(|e| GroundTruthError::io(root, e))?;
        let mut frames: Vec<u32> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                name.strip_prefix("frame-")?.strip_suffix(".depth.png")?.parse().ok()
            })
            .collect();
        frames.sort_unstable();
        if frames.is_empty() {
            return Err(GroundTruthError::format(root, "no frame-XXXXXX.depth.png files"));
        }
        // 3DMatch keeps `camera-intrinsics.txt` beside the `seq-NN` folders, 7-Scenes in them.
        let k_path = [
            root.join("camera-intrinsics.txt"),
            root.join("../camera-intrinsics.txt"),
        ]
        .into_iter()
        .find(|p| p.is_file());
        let intrinsics = match k_path {
            Some(k_path) => {
                let k = read_numbers(&k_path)?;
                if k.len() != 9 {
                    return Err(GroundTruthError::format(&k_path, "a 3×3 matrix expected"));
                }
                PinholeIntrinsics::new(k[0], k[4], k[2], k[5])
            }
            None => SEVEN_SCENES_INTRINSICS,
        };
        Ok(Self {
            root: root.to_path_buf(),
            intrinsics,
            frames,
        })
    }

    fn path(&self, id: u32, suffix: &str) -> PathBuf {
        self.root.join(format!("frame-{id:06}.{suffix}"))
    }
}

impl RgbdSequence for SevenScenesSequence {
    fn name(&self) -> String {
        crate::rgbd::folder_name(&self.root)
    }

    fn frame_ids(&self) -> Vec<u32> {
        self.frames.clone()
    }

    fn load(&self, id: u32) -> Result<RgbdFrame, GroundTruthError> {
        let color_path = ["color.png", "color.jpg"]
            .iter()
            .map(|s| self.path(id, s))
            .find(|p| p.exists())
            .ok_or_else(|| GroundTruthError::format(self.path(id, "color.png"), "colour image is missing"))?;
        let depth_path = self.path(id, "depth.png");
        let depth = read_depth_u16(&depth_path, 0.001, &[65535])?;
        check_same_size(&color_path, &depth_path, &depth)?;
        let pose_path = self.path(id, "pose.txt");
        let text = std::fs::read_to_string(&pose_path).map_err(|e| GroundTruthError::io(&pose_path, e))?;
        let world_from_cam = Some(parse_pose_matrix(&text).map_err(|m| GroundTruthError::format(&pose_path, m))?);
        Ok(RgbdFrame {
            id,
            color_path,
            depth,
            intrinsics: self.intrinsics,
            world_from_cam,
            moving_mask: None,
        })
    }
}
