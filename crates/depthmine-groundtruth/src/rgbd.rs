//! One interface over every RGB-D layout: a sequence lists its frames (by the
//! layout's own numbers) and loads each with its colour image, metric depth,
//! intrinsics (as published, principal point possibly off-centre) and pose.

use std::path::PathBuf;

use nalgebra::{Isometry3, Point2, Point3};

use crate::depth_map::DepthMap;
use crate::error::GroundTruthError;
use crate::intrinsics::PinholeIntrinsics;

/// One frame with ground truth.
#[derive(Debug, Clone)]
pub struct RgbdFrame {
    /// The layout's own frame number.
    pub id: u32,
    /// The colour image.
    pub color_path: PathBuf,
    /// Metres (or the layout's unit where it has no metric scale), NaN where invalid.
    pub depth: DepthMap,
    /// The camera's intrinsics.
    pub intrinsics: PinholeIntrinsics,
    /// Camera-to-world, when the layout has poses.
    pub world_from_cam: Option<Isometry3<f64>>,
    /// Pixels of independently moving objects (where static-scene reprojection does not hold).
    pub moving_mask: Option<Vec<bool>>,
}

/// A sequence of RGB-D frames.
pub trait RgbdSequence: Send + Sync {
    /// A name for reports (usually the folder).
    fn name(&self) -> String;
    /// Frame numbers, ascending.
    fn frame_ids(&self) -> Vec<u32>;
    /// Loads one frame; errors name the file.
    fn load(&self, id: u32) -> Result<RgbdFrame, GroundTruthError>;
    /// The synthetic scenario the sequence was generated with, if any.
    fn scenario(&self) -> Option<String> {
        None
    }
}

/// The last component of a sequence folder, for reports.
pub fn folder_name(root: &std::path::Path) -> String {
    root.file_name()
        .map_or_else(|| root.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// Size of an image file, its format read from the content (some `.png` files are TIFFs).
pub fn image_size(path: &std::path::Path) -> Result<(u32, u32), GroundTruthError> {
    image::ImageReader::open(path)
        .map_err(|e| GroundTruthError::io(path, e))?
        .with_guessed_format()
        .map_err(|e| GroundTruthError::io(path, e))?
        .into_dimensions()
        .map_err(|e| GroundTruthError::Image {
            path: path.to_path_buf(),
            source: e,
        })
}

/// Fails unless the colour image at `color` has the depth map's size.
pub fn check_same_size(
    color: &std::path::Path,
    depth_path: &std::path::Path,
    depth: &DepthMap,
) -> Result<(), GroundTruthError> {
    let (w, h) = image_size(color)?;
    if (w as usize, h as usize) != (depth.width, depth.height) {
        return Err(GroundTruthError::format(
            color,
            format!(
                "colour is {w}×{h} but depth {} is {}×{}",
                depth_path.display(),
                depth.width,
                depth.height
            ),
        ));
    }
    Ok(())
}

/// How well frame i's depth, moved into frame j with the GT poses, agrees with frame j's depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReprojectionCheck {
    /// Pixels of frame i with valid depth that land inside frame j on valid depth.
    pub compared: usize,
    /// Of those, the ones within the relative tolerance.
    pub agreeing: usize,
}

impl ReprojectionCheck {
    /// The share of compared pixels that agree.
    pub fn fraction(&self) -> f64 {
        self.agreeing as f64 / self.compared.max(1) as f64
    }
}

/// Reprojects every `step`-th pixel of `a` into `b` and compares depths (|z_b − z| ≤ tol·z).
/// Frame b's depth is interpolated bilinearly in inverse depth at the sub-pixel position
/// (exact on planes, where 1/z is affine in the pixel coordinates); the four neighbours must
/// be valid. Pixels in either frame's moving mask are skipped. `None` without poses.
pub fn reprojection_check(
    a: &RgbdFrame,
    b: &RgbdFrame,
    relative_tolerance: f64,
    step: usize,
) -> Option<ReprojectionCheck> {
    let cam_b_from_cam_a = b.world_from_cam?.inverse() * a.world_from_cam?;
    let (mut compared, mut agreeing) = (0, 0);
    let masked = |f: &RgbdFrame, i: usize| f.moving_mask.as_ref().is_some_and(|m| m[i]);
    let (wb, hb) = (b.depth.width, b.depth.height);
    for y in (0..a.depth.height).step_by(step.max(1)) {
        for x in (0..a.depth.width).step_by(step.max(1)) {
            let i = y * a.depth.width + x;
            let z = f64::from(a.depth.depth_m[i]);
            if !z.is_finite() || masked(a, i) {
                continue;
            }
            let p = cam_b_from_cam_a * Point3::from(a.intrinsics.unproject(&Point2::new(x as f64, y as f64), z));
            if p.z <= 0.0 {
                continue;
            }
            let q = b.intrinsics.project(&p.coords);
            if !(q.x >= 0.0 && q.y >= 0.0 && q.x <= (wb - 1) as f64 && q.y <= (hb - 1) as f64) {
                continue;
            }
            let (x0, y0) = ((q.x.floor() as usize).min(wb - 2), (q.y.floor() as usize).min(hb - 2));
            let (fx, fy) = (q.x - x0 as f64, q.y - y0 as f64);
            let corners = [
                y0 * wb + x0,
                y0 * wb + x0 + 1,
                (y0 + 1) * wb + x0,
                (y0 + 1) * wb + x0 + 1,
            ];
            if corners.iter().any(|&j| !b.depth.depth_m[j].is_finite() || masked(b, j)) {
                continue;
            }
            let inv = corners.map(|j| 1.0 / f64::from(b.depth.depth_m[j]));
            let inv_zb = (inv[0] * (1.0 - fx) + inv[1] * fx) * (1.0 - fy) + (inv[2] * (1.0 - fx) + inv[3] * fx) * fy;
            let zb = 1.0 / inv_zb;
            compared += 1;
            if (zb - p.z).abs() <= relative_tolerance * p.z {
                agreeing += 1;
            }
        }
    }
    Some(ReprojectionCheck { compared, agreeing })
}
