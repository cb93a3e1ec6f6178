//! FlyingThings3D (Scene Flow) layout, one sequence folder: `left/NNNN.png` (clean or final
//! pass), `disparity/NNNN.pfm` (left disparity, px) and `camera_data.txt` with, per frame,
//! `Frame N`, `L` + 16 numbers and `R` + 16 numbers: 4×4 camera-to-world matrices, row-major,
//! in Blender's camera convention (x right, y up, z backwards), which is turned into ours
//! (y down, z forward). Intrinsics are the data set's published fx = fy = 1050 px, principal
//! point (479.5, 269.5); depth = fx·baseline / d with the data set's baseline of 1 scene unit.
//! No FlyingThings3D data is available here: the reader is tested on files written in its
//! format, not on the real release.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Matrix4, Translation3};

use crate::depth_map::depth_from_disparity;
use crate::error::GroundTruthError;
use crate::intrinsics::PinholeIntrinsics;
use crate::pfm::read_pfm;
use crate::rgbd::{check_same_size, RgbdFrame, RgbdSequence};

/// The intrinsics of FlyingThings3D's renders (960×540).
pub const FLYINGTHINGS_INTRINSICS: PinholeIntrinsics = PinholeIntrinsics {
    fx: 1050.0,
    fy: 1050.0,
    cx: 479.5,
    cy: 269.5,
};
/// Its stereo baseline (scene units).
pub const FLYINGTHINGS_BASELINE: f64 = 1.0;

/// A FlyingThings3D sequence (frames, disparity, camera data).
#[derive(Debug, Clone)]
pub struct FlyingThingsSequence {
    /// The sequence folder.
    pub root: PathBuf,
    frames: Vec<(u32, Isometry3<f64>)>,
}

/// Camera-to-world in our convention from a Blender camera-to-world matrix.
fn from_blender(path: &Path, v: &[f64]) -> Result<Isometry3<f64>, GroundTruthError> {
    if v.len() != 16 || !v.iter().all(|x| x.is_finite()) {
        return Err(GroundTruthError::format(path, "a camera matrix needs 16 numbers"));
    }
    let m = Matrix4::from_row_slice(v);
    let flip = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, -1.0, -1.0));
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0) * flip;
    let rot = crate::pose::rotation_from_matrix(&r).map_err(|m| GroundTruthError::format(path, m))?;
    Ok(Isometry3::from_parts(
        Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        rot,
    ))
}

impl FlyingThingsSequence {
    /// Opens a sequence folder; an error names what is missing.
    pub fn open(root: &Path) -> Result<Self, GroundTruthError> {
        let path = root.join("camera_data.txt");
        let text = std::fs::read_to_string(&path).map_err(|e| GroundTruthError::io(&path, e))?;
        let mut frames = Vec::new();
        let mut current: Option<u32> = None;
        for (n, line) in text.lines().enumerate() {
            let mut parts = line.split_whitespace();
            match parts.next() {
                Some("Frame") => {
                    current = Some(
                        parts
                            .next()
                            .and_then(|s| s.parse().ok())
                            .ok_or_else(|| GroundTruthError::format(&path, format!("line {}: bad frame", n + 1)))?,
                    )
                }
                Some("L") => {
                    let id = current
                        .ok_or_else(|| GroundTruthError::format(&path, format!("line {}: L before Frame", n + 1)))?;
                    let v: Vec<f64> = parts
                        .map(|s| {
                            s.parse().map_err(|_| {
                                GroundTruthError::format(&path, format!("line {}: not a number: {s:?}", n + 1))
                            })
                        })
                        .collect::<Result<_, _>>()?;
                    frames.push((id, from_blender(&path, &v)?));
                }
                _ => {}
            }
        }
        if frames.is_empty() {
            return Err(GroundTruthError::format(&path, "no frames"));
        }
        frames.sort_by_key(|f| f.0);
        Ok(Self {
            root: root.to_path_buf(),
            frames,
        })
    }
}

impl RgbdSequence for FlyingThingsSequence {
    fn name(&self) -> String {
        crate::rgbd::folder_name(&self.root)
    }

    fn frame_ids(&self) -> Vec<u32> {
        self.frames.iter().map(|f| f.0).collect()
    }

    fn load(&self, id: u32) -> Result<RgbdFrame, GroundTruthError> {
        let pose = self
            .frames
            .iter()
            .find(|f| f.0 == id)
            .map(|f| f.1)
            .ok_or_else(|| GroundTruthError::format(self.root.join("camera_data.txt"), format!("no frame {id}")))?;
        let disp_path = self.root.join("disparity").join(format!("{id:04}.pfm"));
        let disp = read_pfm(&disp_path)?;
        let k = FLYINGTHINGS_INTRINSICS;
        // Some FlyingThings3D releases store left disparities as negative values.
        let disp = crate::pfm::PfmImage {
            data: disp.data.iter().map(|d| d.abs()).collect(),
            ..disp
        };
        let depth = depth_from_disparity(&disp, k.fx * FLYINGTHINGS_BASELINE, 0.0);
        let color_path = self.root.join("left").join(format!("{id:04}.png"));
        check_same_size(&color_path, &disp_path, &depth)?;
        Ok(RgbdFrame {
            id,
            color_path,
            depth,
            intrinsics: k,
            world_from_cam: Some(pose),
            moving_mask: None,
        })
    }
}
