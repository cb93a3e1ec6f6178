//! TUM RGB-D layout: `rgb.txt` and `depth.txt` (`timestamp path` lines), `groundtruth.txt`
//! (`timestamp tx ty tz qx qy qz qw`, camera-to-world), 16-bit depth in 1/5000 m.
//! Depth and pose are associated to each colour frame by the nearest timestamp
//! (within 20 ms). Frame numbers are 0-based line indices of `rgb.txt`. Intrinsics come
//! from `intrinsics.txt` (`fx fy cx cy`) when present, else from the caller.
//! An optional `mask.txt` (`timestamp path`) lists moving-object masks (8-bit, non-zero = moving).

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::depth_map::read_depth_u16;
use crate::error::GroundTruthError;
use crate::intrinsics::PinholeIntrinsics;
use crate::pose::world_from_cam_from_tum_line;
use crate::rgbd::{RgbdFrame, RgbdSequence};
use crate::simple_layout::read_intrinsics_sidecar;

/// Largest timestamp difference for an association, seconds.
const MAX_DT_S: f64 = 0.02;
/// TUM's depth unit.
pub const TUM_METRES_PER_UNIT: f32 = 1.0 / 5000.0;

#[derive(Debug, Clone)]
struct TumFrame {
    color: PathBuf,
    depth: PathBuf,
    mask: Option<PathBuf>,
    world_from_cam: Option<Isometry3<f64>>,
}

/// A TUM RGB-D sequence (rgb/, depth/ at 1/5000 m, groundtruth.txt).
#[derive(Debug, Clone)]
pub struct TumSequence {
    /// The sequence folder.
    pub root: PathBuf,
    /// The intrinsics used.
    pub intrinsics: PinholeIntrinsics,
    frames: Vec<TumFrame>,
}

fn read_list(path: &Path) -> Result<Vec<(f64, Vec<String>)>, GroundTruthError> {
    let text = std::fs::read_to_string(path).map_err(|e| GroundTruthError::io(path, e))?;
    parse_list(&text).map_err(|m| GroundTruthError::format(path, m))
}

/// A TUM trajectory (`groundtruth.txt`): `timestamp tx ty tz qx qy qz qw` per line, camera to
/// world; every token must parse (a dropped token would shift the pose).
pub fn parse_trajectory(text: &str) -> Result<Vec<(f64, Isometry3<f64>)>, String> {
    parse_list(text)?
        .into_iter()
        .map(|(t, v)| {
            let nums: Vec<f64> = v
                .iter()
                .map(|s| s.parse().map_err(|_| format!("pose at {t}: not a number: {s:?}")))
                .collect::<Result<_, _>>()?;
            let arr: [f64; 7] = nums
                .try_into()
                .map_err(|_| format!("pose at {t}: 7 numbers expected"))?;
            let pose = world_from_cam_from_tum_line(&arr).ok_or_else(|| format!("pose at {t}: invalid"))?;
            Ok((t, pose))
        })
        .collect()
}

/// Lines of `timestamp token…` (blank and `#` lines skipped).
fn parse_list(text: &str) -> Result<Vec<(f64, Vec<String>)>, String> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut parts = line.split_whitespace();
        let t: f64 = parts
            .next()
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| format!("line {}: no timestamp", n + 1))?;
        out.push((t, parts.map(str::to_string).collect()));
    }
    Ok(out)
}

fn nearest<T>(list: &[(f64, T)], t: f64) -> Option<&T> {
    list.iter()
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
        .filter(|e| (e.0 - t).abs() <= MAX_DT_S)
        .map(|e| &e.1)
}

impl TumSequence {
    /// Opens a sequence folder, with `intrinsics.txt` or else `default_intrinsics`.
    pub fn open(root: &Path, default_intrinsics: Option<PinholeIntrinsics>) -> Result<Self, GroundTruthError> {
        let rgb = read_list(&root.join("rgb.txt"))?;
        let intrinsics = match read_intrinsics_sidecar(&root.join("intrinsics.txt")) {
            Ok((k, _)) => k,
            Err(_) => default_intrinsics.ok_or_else(|| {
                GroundTruthError::format(root.join("intrinsics.txt"), "missing, and no intrinsics were given")
            })?,
        };
        let depth = read_list(&root.join("depth.txt"))?;
        let gt_path = root.join("groundtruth.txt");
        let poses: Vec<(f64, Isometry3<f64>)> = if gt_path.exists() {
            let text = std::fs::read_to_string(&gt_path).map_err(|e| GroundTruthError::io(&gt_path, e))?;
            parse_trajectory(&text).map_err(|m| GroundTruthError::format(&gt_path, m))?
        } else {
            Vec::new()
        };
        let masks = if root.join("mask.txt").exists() {
            read_list(&root.join("mask.txt"))?
        } else {
            Vec::new()
        };
        let mut frames = Vec::new();
        for (t, parts) in &rgb {
            let color = root.join(
                parts
                    .first()
                    .ok_or_else(|| GroundTruthError::format(root.join("rgb.txt"), format!("{t}: no path")))?,
            );
            let depth = nearest(&depth, *t)
                .and_then(|p| p.first())
                .map(|p| root.join(p))
                .ok_or_else(|| {
                    GroundTruthError::format(root.join("depth.txt"), format!("no depth within {MAX_DT_S} s of {t}"))
                })?;
            let mask = nearest(&masks, *t).and_then(|p| p.first()).map(|p| root.join(p));
            frames.push(TumFrame {
                color,
                depth,
                mask,
                world_from_cam: nearest(&poses, *t).copied(),
            });
        }
        if frames.is_empty() {
            return Err(GroundTruthError::format(root.join("rgb.txt"), "no frames"));
        }
        Ok(Self {
            root: root.to_path_buf(),
            intrinsics,
            frames,
        })
    }
}

impl RgbdSequence for TumSequence {
    fn name(&self) -> String {
        crate::rgbd::folder_name(&self.root)
    }

    fn frame_ids(&self) -> Vec<u32> {
        (0..self.frames.len() as u32).collect()
    }

    /// `scenario` of the `scenario.json` that `depthmine synth` writes beside the sequence.
    fn scenario(&self) -> Option<String> {
        let text = std::fs::read_to_string(self.root.join("scenario.json")).ok()?;
        let key = "\"scenario\":";
        let rest = &text[text.find(key)? + key.len()..];
        let start = rest.find('"')? + 1;
        let end = start + rest[start..].find('"')?;
        Some(rest[start..end].to_string())
    }

    fn load(&self, id: u32) -> Result<RgbdFrame, GroundTruthError> {
        let f = self
            .frames
            .get(id as usize)
            .ok_or_else(|| GroundTruthError::format(self.root.join("rgb.txt"), format!("no frame {id}")))?;
        if !f.color.exists() {
            return Err(GroundTruthError::format(&f.color, "colour image is missing"));
        }
        let depth = read_depth_u16(&f.depth, TUM_METRES_PER_UNIT, &[])?;
        crate::rgbd::check_same_size(&f.color, &f.depth, &depth)?;
        let moving_mask = match &f.mask {
            Some(p) => {
                let img = image::open(p)
                    .map_err(|e| GroundTruthError::Image {
                        path: p.clone(),
                        source: e,
                    })?
                    .to_luma8();
                if (img.width() as usize, img.height() as usize) != (depth.width, depth.height) {
                    return Err(GroundTruthError::format(p, "mask size differs from the depth map"));
                }
                Some(img.as_raw().iter().map(|&v| v != 0).collect())
            }
            None => None,
        };
        Ok(RgbdFrame {
            id,
            color_path: f.color.clone(),
            depth,
            intrinsics: self.intrinsics,
            world_from_cam: f.world_from_cam,
            moving_mask,
        })
    }
}
