//! Focal-length search instead of bundle adjustment (paper §3.1, docs/architecture.md §4):
//! for each focal length on a geometric grid over a range of horizontal
//! fields of view, E = Kᵀ F K is projected onto the essential manifold,
//! decomposed (cheirality picks one of four poses), every point is
//! triangulated and the mean reprojection error (px, both views, points
//! behind a camera at a fixed penalty) is the score. The best grid cell is
//! refined by golden-section search. The whole curve is kept: a flat curve
//! means the focal length was not observable.

use nalgebra::{Matrix3, Point2};
use serde::{Deserialize, Serialize};

use crate::essential::{essential_from_fundamental, project_to_essential, CentredIntrinsics};
use crate::triangulation::TriangulatedPoint;
use crate::types::{ImageSize, Match, RigidTransform};

/// Options of the focal search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FocalSearchOptions {
    /// Narrowest horizontal field of view searched, degrees. Default 20.
    pub min_hfov_deg: f64,
    /// Widest horizontal field of view searched, degrees. Default 120.
    pub max_hfov_deg: f64,
    /// Grid size (geometric spacing in f). Default 64.
    pub grid_size: usize,
    /// Golden-section iterations inside the best grid cell. Default 14 (the bracket, two grid steps
    /// or 7.4 % of f by default, shrinks 850-fold: f to 10⁻⁴, far below noise-limited errors).
    pub refine_iterations: usize,
    /// Reprojection error charged for a point behind either camera, px. Default 10.
    pub behind_penalty_px: f64,
    /// Points used to score the grid (an evenly spaced subset). Default 128.
    pub max_grid_points: usize,
    /// Points used by the golden-section refinement (all points are used for the result). Default 256.
    pub max_refine_points: usize,
    /// Sampson corrections before triangulation. Default 2.
    pub corrections: usize,
    /// Observability: the curve must climb on both sides of its minimum by this fraction of the minimum… Default 0.1.
    pub observability_relative: f64,
    /// …and by at least this many pixels. Default 0.02.
    pub observability_absolute_px: f64,
    /// Observability also needs parallax: the median triangulation angle at f* must reach this. Default 1°.
    pub observability_min_parallax_deg: f64,
}

impl Default for FocalSearchOptions {
    fn default() -> Self {
        Self {
            min_hfov_deg: 20.0,
            max_hfov_deg: 120.0,
            grid_size: 64,
            refine_iterations: 14,
            behind_penalty_px: 10.0,
            max_grid_points: 128,
            max_refine_points: 256,
            corrections: 2,
            observability_relative: 0.1,
            observability_absolute_px: 0.02,
            observability_min_parallax_deg: 1.0,
        }
    }
}

impl FocalSearchOptions {
    /// Checks the options (the error says which is out of range).
    pub fn validate(&self) -> Result<(), &'static str> {
        if !(self.min_hfov_deg > 0.0 && self.min_hfov_deg < self.max_hfov_deg && self.max_hfov_deg < 180.0) {
            return Err("need 0 < min_hfov_deg < max_hfov_deg < 180");
        }
        if self.grid_size < 3 {
            return Err("grid_size must be at least 3");
        }
        if !(self.behind_penalty_px > 0.0 && self.behind_penalty_px.is_finite()) {
            return Err("behind_penalty_px must be positive");
        }
        if self.max_grid_points < 8 || self.max_refine_points < 8 {
            return Err("max_grid_points and max_refine_points must be at least 8");
        }
        Ok(())
    }

    /// The grid of focal lengths, ascending (from the widest to the narrowest field of view).
    pub fn grid(&self, size: ImageSize) -> Vec<f64> {
        let f_min = size.focal_px_for_hfov(self.max_hfov_deg.to_radians());
        let f_max = size.focal_px_for_hfov(self.min_hfov_deg.to_radians());
        let n = self.grid_size;
        let ratio = (f_max / f_min).ln();
        (0..n)
            .map(|k| f_min * (ratio * k as f64 / (n - 1) as f64).exp())
            .collect()
    }
}

/// One point of the score curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FocalSample {
    /// The focal length, pixels.
    pub focal_px: f64,
    /// Its score: mean reprojection error over both views, pixels.
    pub mean_reproj_error_px: f64,
}

/// How well the curve pins the focal length down.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FocalObservability {
    /// The smaller of the curve's climbs left and right of its minimum, over the minimum; large = sharp.
    pub contrast: f64,
    /// Width of the region whose error is within 10 % (and 0.05 px) of the minimum, in log₂ f (octaves).
    pub width_octaves: f64,
    /// Median triangulation angle at the chosen focal length, degrees.
    pub parallax_deg: f64,
    /// The verdict: a sharp minimum (contrast) and enough parallax.
    pub observable: bool,
}

/// The result of scoring one focal length.
#[derive(Debug, Clone)]
pub struct FocalEvaluation {
    /// The focal length, pixels.
    pub focal_px: f64,
    /// Mean reprojection error over both views, pixels.
    pub mean_reproj_error_px: f64,
    /// The pose chosen by cheirality.
    pub cam2_from_cam1: RigidTransform,
    /// E = KᵀFK projected onto the essential manifold.
    pub essential: Matrix3<f64>,
}

/// Inlier correspondences relative to the principal point, px, as structure of arrays
/// (the scoring loop below is branch-free over them, so the compiler vectorises it).
pub(crate) struct CentredMatches {
    pub x1: Vec<f64>,
    pub y1: Vec<f64>,
    pub x2: Vec<f64>,
    pub y2: Vec<f64>,
}

impl CentredMatches {
    pub fn new(matches: &[Match], indices: &[usize], size: ImageSize) -> Self {
        let pp = size.principal_point();
        let pick = |f: &dyn Fn(&Match) -> f64| indices.iter().map(|&i| f(&matches[i])).collect::<Vec<f64>>();
        Self {
            x1: pick(&|m| m.point_in_image1.x - pp.x),
            y1: pick(&|m| m.point_in_image1.y - pp.y),
            x2: pick(&|m| m.point_in_image2.x - pp.x),
            y2: pick(&|m| m.point_in_image2.y - pp.y),
        }
    }

    pub fn len(&self) -> usize {
        self.x1.len()
    }

    /// The points at `indices`.
    fn subset(&self, indices: &[usize]) -> Self {
        let pick = |v: &[f64]| indices.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        Self {
            x1: pick(&self.x1),
            y1: pick(&self.y1),
            x2: pick(&self.x2),
            y2: pick(&self.y2),
        }
    }

    /// Normalised observations of point `i` at focal length 1/`inv_f`.
    pub fn normalized(&self, i: usize, inv_f: f64) -> (Point2<f64>, Point2<f64>) {
        (
            Point2::new(self.x1[i] * inv_f, self.y1[i] * inv_f),
            Point2::new(self.x2[i] * inv_f, self.y2[i] * inv_f),
        )
    }
}

/// Sum of per-point errors (px) for one pose (a point behind a camera counts `penalty_px`).
///
/// Each observation pair is moved onto E's epipolar constraint by `corrections` Sampson
/// corrections ([`FocalSearchOptions::corrections`], as the final triangulation does);
/// the corrected rays then meet, so the triangulated point reprojects onto the corrected
/// observations and its reprojection error is the correction distance. Depth signs come
/// from the ray parameters of the midpoint solution (λ1 = z in camera 1, λ2 = z in camera 2).
fn score_pose(
    e: &Matrix3<f64>,
    pose: &RigidTransform,
    focal_px: f64,
    pts: &CentredMatches,
    penalty_px: f64,
    corrections: usize,
) -> f64 {
    let inv_f = 1.0 / focal_px;
    let rt = pose.rotation.transpose();
    let c = -(rt * pose.translation);
    let (e00, e01, e02, e10, e11, e12, e20, e21, e22) = (
        e[(0, 0)],
        e[(0, 1)],
        e[(0, 2)],
        e[(1, 0)],
        e[(1, 1)],
        e[(1, 2)],
        e[(2, 0)],
        e[(2, 1)],
        e[(2, 2)],
    );
    let mut sum = 0.0;
    for i in 0..pts.len() {
        let (n1x, n1y, n2x, n2y) = (
            pts.x1[i] * inv_f,
            pts.y1[i] * inv_f,
            pts.x2[i] * inv_f,
            pts.y2[i] * inv_f,
        );
        let (mut c1x, mut c1y, mut c2x, mut c2y) = (n1x, n1y, n2x, n2y);
        for _ in 0..corrections {
            let l2x = e00 * c1x + e01 * c1y + e02;
            let l2y = e10 * c1x + e11 * c1y + e12;
            let l2z = e20 * c1x + e21 * c1y + e22;
            let l1x = e00 * c2x + e10 * c2y + e20;
            let l1y = e01 * c2x + e11 * c2y + e21;
            let r = c2x * l2x + c2y * l2y + l2z;
            let lin = r - (l1x * (c1x - n1x) + l1y * (c1y - n1y) + l2x * (c2x - n2x) + l2y * (c2y - n2y));
            let lambda = lin / (l2x * l2x + l2y * l2y + l1x * l1x + l1y * l1y);
            c1x = n1x - lambda * l1x;
            c1y = n1y - lambda * l1y;
            c2x = n2x - lambda * l2x;
            c2y = n2y - lambda * l2y;
        }
        let d2x = rt[(0, 0)] * c2x + rt[(0, 1)] * c2y + rt[(0, 2)];
        let d2y = rt[(1, 0)] * c2x + rt[(1, 1)] * c2y + rt[(1, 2)];
        let d2z = rt[(2, 0)] * c2x + rt[(2, 1)] * c2y + rt[(2, 2)];
        let a11 = c1x * c1x + c1y * c1y + 1.0;
        let a12 = c1x * d2x + c1y * d2y + d2z;
        let a22 = d2x * d2x + d2y * d2y + d2z * d2z;
        let b1 = c1x * c.x + c1y * c.y + c.z;
        let b2 = d2x * c.x + d2y * c.y + d2z * c.z;
        let det = a11 * a22 - a12 * a12;
        let depth1_num = b1 * a22 - b2 * a12;
        let depth2_num = b1 * a12 - b2 * a11;
        let in_front = det > 1e-14 * a11 * a22 && depth1_num > 0.0 && depth2_num > 0.0;
        let err = 0.5
            * focal_px
            * (((c1x - n1x) * (c1x - n1x) + (c1y - n1y) * (c1y - n1y)).sqrt()
                + ((c2x - n2x) * (c2x - n2x) + (c2y - n2y) * (c2y - n2y)).sqrt());
        let err = if err.is_nan() { penalty_px } else { err.min(penalty_px) };
        sum += if in_front { err } else { penalty_px };
    }
    sum
}

/// Whether point `i` triangulates in front of both cameras (signs of the midpoint ray
/// parameters, no correction: only used to choose among the four poses).
pub(crate) fn in_front_uncorrected(pts: &CentredMatches, i: usize, inv_f: f64, pose: &RigidTransform) -> bool {
    let d1 = nalgebra::Vector3::new(pts.x1[i] * inv_f, pts.y1[i] * inv_f, 1.0);
    let rt = pose.rotation.transpose();
    let d2 = rt * nalgebra::Vector3::new(pts.x2[i] * inv_f, pts.y2[i] * inv_f, 1.0);
    let c = -(rt * pose.translation);
    let (a11, a12, a22) = (d1.dot(&d1), d1.dot(&d2), d2.dot(&d2));
    let (b1, b2) = (d1.dot(&c), d2.dot(&c));
    let det = a11 * a22 - a12 * a12;
    det > 1e-14 * a11 * a22 && b1 * a22 - b2 * a12 > 0.0 && b1 * a12 - b2 * a11 > 0.0
}

/// How many of `pts` triangulate in front of both cameras at `focal_px` (uncorrected rays).
pub(crate) fn count_in_front(pts: &CentredMatches, focal_px: f64, pose: &RigidTransform) -> usize {
    let inv_f = 1.0 / focal_px;
    (0..pts.len())
        .filter(|&i| in_front_uncorrected(pts, i, inv_f, pose))
        .count()
}

/// Scores one focal length on `pts`.
pub(crate) fn evaluate_focal(
    fundamental: &Matrix3<f64>,
    size: ImageSize,
    focal_px: f64,
    pts: &CentredMatches,
    options: &FocalSearchOptions,
) -> Option<FocalEvaluation> {
    let intrinsics = CentredIntrinsics::new(focal_px, size);
    let projected = project_to_essential(&essential_from_fundamental(fundamental, &intrinsics))?;
    let inv_f = 1.0 / focal_px;
    // Cheirality on a few points picks the pose; the score then uses every point.
    const CHEIRALITY_POINTS: usize = 24;
    let step = (pts.len() / CHEIRALITY_POINTS).max(1);
    let mut best_pose = None;
    let mut best_front = 0usize;
    for pose in projected.candidate_poses() {
        let front = (0..pts.len())
            .step_by(step)
            .filter(|&i| in_front_uncorrected(pts, i, inv_f, &pose))
            .count();
        if best_pose.is_none() || front > best_front {
            best_front = front;
            best_pose = Some(pose);
        }
    }
    let pose = best_pose?;
    let sum = score_pose(
        &projected.essential,
        &pose,
        focal_px,
        pts,
        options.behind_penalty_px,
        options.corrections,
    );
    Some(FocalEvaluation {
        focal_px,
        mean_reproj_error_px: sum / pts.len().max(1) as f64,
        cam2_from_cam1: pose,
        essential: projected.essential,
    })
}

/// Reprojection error of one point in px, or the penalty if it is behind a camera.
pub(crate) fn point_error_px(p: &TriangulatedPoint, focal_px: f64, options: &FocalSearchOptions) -> f64 {
    if p.in_front {
        (p.reproj_error_normalized * focal_px).min(options.behind_penalty_px)
    } else {
        options.behind_penalty_px
    }
}

/// Result of the search.
#[derive(Debug, Clone)]
pub struct FocalSearchResult {
    /// The best focal length found.
    pub best: FocalEvaluation,
    /// The grid curve, ascending in f.
    pub curve: Vec<FocalSample>,
}

/// Evenly spaced subset of `0..n` with at most `max` elements.
fn even_subset(n: usize, max: usize) -> Vec<usize> {
    if n <= max {
        return (0..n).collect();
    }
    (0..max).map(|k| k * n / max).collect()
}

/// Searches the focal length for `fundamental` over the inlier correspondences in `pts`.
pub(crate) fn search_focal(
    fundamental: &Matrix3<f64>,
    size: ImageSize,
    pts: &CentredMatches,
    options: &FocalSearchOptions,
) -> Option<FocalSearchResult> {
    let grid_points = pts.subset(&even_subset(pts.len(), options.max_grid_points));
    let refine_points = pts.subset(&even_subset(pts.len(), options.max_refine_points));
    let grid = options.grid(size);
    let mut curve = Vec::with_capacity(grid.len());
    let mut best_k = None;
    let mut best_err = f64::INFINITY;
    for (k, &f) in grid.iter().enumerate() {
        let err = evaluate_focal(fundamental, size, f, &grid_points, options)
            .map_or(options.behind_penalty_px, |e| e.mean_reproj_error_px);
        if err < best_err {
            best_err = err;
            best_k = Some(k);
        }
        curve.push(FocalSample {
            focal_px: f,
            mean_reproj_error_px: err,
        });
    }
    let best_k = best_k?;
    // Golden-section search in log f over the cell around the best grid value.
    let lo = grid[best_k.saturating_sub(1)].ln();
    let hi = grid[(best_k + 1).min(grid.len() - 1)].ln();
    let score = |u: f64| {
        evaluate_focal(fundamental, size, u.exp(), &refine_points, options)
            .map_or(f64::INFINITY, |e| e.mean_reproj_error_px)
    };
    let inv_phi = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let mut c = b - inv_phi * (b - a);
    let mut d = a + inv_phi * (b - a);
    let (mut fc, mut fd) = (score(c), score(d));
    for _ in 0..options.refine_iterations {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - inv_phi * (b - a);
            fc = score(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + inv_phi * (b - a);
            fd = score(d);
        }
    }
    let (u_best, err_best) = if fc < fd { (c, fc) } else { (d, fd) };
    let focal_px = if err_best <= best_err {
        u_best.exp()
    } else {
        grid[best_k]
    };
    let best = evaluate_focal(fundamental, size, focal_px, pts, options)?;
    Some(FocalSearchResult { best, curve })
}

/// Derives the observability measure from the grid curve and the parallax at f*.
///
/// A flat curve (pure translation, planar scenes) leaves f undetermined. Under (near-)pure
/// rotation the curve can still have a minimum (f is fixed by the infinite homography),
/// but F itself is then arbitrary and the points carry no depth, so such a
/// reconstruction is not counted as observing f either: that is what the parallax gate is for.
pub fn observability_of(curve: &[FocalSample], parallax_rad: f64, options: &FocalSearchOptions) -> FocalObservability {
    let errors: Vec<f64> = curve.iter().map(|s| s.mean_reproj_error_px).collect();
    let (argmin, min) =
        errors.iter().copied().enumerate().fold(
            (0, f64::INFINITY),
            |best, (k, e)| if e < best.1 { (k, e) } else { best },
        );
    // How far the curve climbs on each side of its minimum; a minimum needs walls on both
    // sides (a plateau that only rises on one side, as in sideways translation, pins nothing).
    let left_rise = errors[..argmin].iter().fold(0.0f64, |m, &e| m.max(e - min));
    let right_rise = errors[argmin + 1..].iter().fold(0.0f64, |m, &e| m.max(e - min));
    let rise = left_rise.min(right_rise);
    let contrast = if min.is_finite() { rise / min.max(1e-9) } else { 0.0 };
    let tolerance = (0.1 * min).max(options.observability_absolute_px);
    let near: Vec<f64> = curve
        .iter()
        .filter(|s| s.mean_reproj_error_px <= min + tolerance)
        .map(|s| s.focal_px.log2())
        .collect();
    let width_octaves = match (near.first(), near.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    let parallax_deg = parallax_rad.to_degrees();
    let sharp = rise > (options.observability_relative * min).max(options.observability_absolute_px);
    let observable = sharp && parallax_deg >= options.observability_min_parallax_deg;
    FocalObservability {
        contrast,
        width_octaves,
        parallax_deg,
        observable,
    }
}
