//! TUM RGB-D layout: `rgb.txt` and `depth.txt` (`timestamp path` lines), `groundtruth.txt`
//! (`timestamp tx ty tz qx qy qz qw`, camera-to-world), 16-bit depth in 1/5000 m.
//! Depth and pose are associated to each colour frame by the nearest timestamp
//! (within 20 ms), or read from `associate.txt` (`t_rgb rgb_path t_depth depth_path` lines,
//! as TUM's `associate.py` writes it) when there is no `rgb.txt`. Entries whose colour or depth
//! image is not in the folder (a partial copy of a sequence) are skipped. Frame numbers are
//! 0-based indices of the frames kept, in list order. Intrinsics come
//! from `intrinsics.txt` (`fx fy cx cy`) when present, else from the caller.
//! An optional `mask.txt` (`timestamp path`) lists moving-object masks (8-bit, non-zero = moving).

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::depth_map::read_depth_u16;
use crate::error::GroundTruthError;
use crate::intrinsics::PinholeIntrinsics;
use crate::pose::{world_from_cam_from_tum_line, PoseParseError};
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
pub fn parse_trajectory(text: &str) -> Result<Vec<(f64, Isometry3<f64>)>, PoseParseError> {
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
fn parse_list(text: &str) -> Result<Vec<(f64, Vec<String>)>, PoseParseError> {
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

/// (colour timestamp, colour path, depth path) of every listed frame whose colour image is in
/// the folder: each `rgb.txt` entry with the nearest `depth.txt` entry, or `associate.txt`'s
/// lines when there is no `rgb.txt` (`rgb` is then empty).
fn associations(
    root: &Path,
    rgb: &[(f64, Vec<String>)],
    depth: &[(f64, Vec<String>)],
) -> Result<Vec<(f64, PathBuf, PathBuf)>, GroundTruthError> {
    let associate = root.join("associate.txt");
    if !root.join("rgb.txt").exists() && associate.exists() {
        return read_list(&associate)?
            .into_iter()
            .map(|(t, parts)| match parts.as_slice() {
                [color, _, depth, ..] => Ok((t, root.join(color), root.join(depth))),
                _ => Err(GroundTruthError::format(
                    &associate,
                    format!("{t}: `t_rgb rgb_path t_depth depth_path` expected"),
                )),
            })
            .collect();
    }
    rgb.iter()
        .filter(|(_, parts)| parts.first().is_none_or(|p| root.join(p).is_file()))
        .map(|(t, parts)| {
            let color = parts
                .first()
                .ok_or_else(|| GroundTruthError::format(root.join("rgb.txt"), format!("{t}: no path")))?;
            let depth = nearest(depth, *t).and_then(|p| p.first()).ok_or_else(|| {
                GroundTruthError::format(root.join("depth.txt"), format!("no depth within {MAX_DT_S} s of {t}"))
            })?;
            Ok((*t, root.join(color), root.join(depth)))
        })
        .collect()
}

impl TumSequence {
    /// Opens a sequence folder, with `intrinsics.txt` or else `default_intrinsics`.
    pub fn open(root: &Path, default_intrinsics: Option<PinholeIntrinsics>) -> Result<Self, GroundTruthError> {
        let from_associate = !root.join("rgb.txt").exists() && root.join("associate.txt").exists();
        let rgb = if from_associate {
            Vec::new()
        } else {
            read_list(&root.join("rgb.txt"))?
        };
        let intrinsics = match read_intrinsics_sidecar(&root.join("intrinsics.txt")) {
            Ok((k, _)) => k,
            Err(_) => default_intrinsics.ok_or_else(|| {
                GroundTruthError::format(root.join("intrinsics.txt"), "missing, and no intrinsics were given")
            })?,
        };
        let depth = if from_associate {
            Vec::new()
        } else {
            // Only depth maps that are here can be associated.
            let mut listed = read_list(&root.join("depth.txt"))?;
            listed.retain(|(_, p)| p.first().is_some_and(|p| root.join(p).is_file()));
            listed
        };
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
        for (t, color, depth) in associations(root, &rgb, &depth)? {
            if !color.exists() {
                continue;
            }
            let mask = nearest(&masks, t).and_then(|p| p.first()).map(|p| root.join(p));
            frames.push(TumFrame {
                color,
                depth,
                mask,
                world_from_cam: nearest(&poses, t).copied(),
            });
        }
        if frames.is_empty() {
            return Err(GroundTruthError::format(
                root.join("rgb.txt"),
                "no frame whose colour image is in the folder",
            ));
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
