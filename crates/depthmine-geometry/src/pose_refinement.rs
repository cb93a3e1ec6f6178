//! Joint refinement of the focal length and the relative pose on the inliers.
//!
//! The focal search fixes F and only chooses f: R and t then come from projecting
//! Kᵀ F K onto the essential manifold, which spends the noise in F's seventh degree of
//! freedom (the one a shared-focal calibrated pair does not have) on the pose and the
//! focal length. This stage starts from the search's (f, R, t) and minimises the
//! Sampson distances (px, Huber loss) under F(f, R, t) = K⁻ᵀ [t]ₓ R K⁻¹ of the matches
//! within a band of the search's F over those six degrees of freedom
//! (Levenberg–Marquardt). It is not bundle adjustment: no 3-D point is a parameter, the
//! reconstruction's points are still exactly F's inliers, and the focal grid curve (the
//! observability cue) is the search's.

use nalgebra::{Matrix3, Matrix6, Point2, Rotation3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::focal_search::CentredMatches;
use crate::fundamental::epipolar_residual;
use crate::types::RigidTransform;

/// Options of the (f, R, t) refinement after the focal search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PoseRefinementOptions {
    /// Refine at all. Default true (false gives the paper's pipeline: pose and focal from the search alone).
    pub enabled: bool,
    /// Levenberg–Marquardt iterations at most. Default 12 (from the search's estimate it converges in 3–6).
    pub max_iterations: usize,
    /// Huber threshold of the loss, px. Default 1 (the inliers' Sampson threshold).
    pub huber_px: f64,
    /// Every match within this Sampson distance (px) of the search's F takes part, not only
    /// the inliers (1 px): the truncated inlier sample leans towards the F that chose it, and
    /// the band lets the noise's tails in, as the graded final F fit does; 0 = the inliers only. Default 2.
    pub band_px: f64,
}

impl Default for PoseRefinementOptions {
    fn default() -> Self {
        Self {
            enabled: true,
            max_iterations: 12,
            huber_px: 1.0,
            band_px: 2.0,
        }
    }
}

impl PoseRefinementOptions {
    /// Checks the options (the error says which is out of range).
    pub fn validate(&self) -> Result<(), &'static str> {
        if !(self.huber_px > 0.0 && self.huber_px.is_finite()) {
            return Err("refinement huber_px must be positive");
        }
        if !(self.band_px >= 0.0 && self.band_px.is_finite()) {
            return Err("refinement band_px must be finite and not negative");
        }
        Ok(())
    }
}

/// The refined model.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RefinedPose {
    pub focal_px: f64,
    pub cam2_from_cam1: RigidTransform,
    /// `[t]ₓ R` of the refined pose.
    pub essential: Matrix3<f64>,
}

/// The model being refined: E's factors and the focal length.
#[derive(Debug, Clone, Copy)]
struct Model {
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    focal_px: f64,
}

impl Model {
    fn essential(&self) -> Matrix3<f64> {
        crate::essential::skew(&self.translation) * self.rotation
    }

    /// Two unit vectors orthogonal to t (and to each other): t's tangent plane.
    fn tangent_basis(&self) -> (Vector3<f64>, Vector3<f64>) {
        let t = self.translation;
        let helper = if t.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let b1 = t.cross(&helper).normalize();
        (b1, t.cross(&b1).normalize())
    }

    /// The model moved by `step`: rotation (left, axis-angle, 0–2), t in its tangent plane (3–4), ln f (5).
    fn moved(&self, step: &Vector6<f64>) -> Self {
        let (b1, b2) = self.tangent_basis();
        let rotation = *Rotation3::new(Vector3::new(step[0], step[1], step[2])).matrix() * self.rotation;
        let translation = (self.translation + b1 * step[3] + b2 * step[4]).normalize();
        Self {
            rotation,
            translation,
            focal_px: self.focal_px * step[5].exp(),
        }
    }
}

/// Signed Sampson distances (px) of every point under the model, written into `out`.
fn residuals(model: &Model, pts: &CentredMatches, out: &mut [f64]) {
    let e = model.essential();
    let f = model.focal_px;
    let inv_f = 1.0 / f;
    for (i, r) in out.iter_mut().enumerate() {
        let n1 = Point2::new(pts.x1[i] * inv_f, pts.y1[i] * inv_f);
        let n2 = Point2::new(pts.x2[i] * inv_f, pts.y2[i] * inv_f);
        let e_i = epipolar_residual(&e, &n1, &n2);
        // In pixels: the normalised residual's gradient w.r.t. pixel coordinates carries 1/f.
        *r = if e_i.gradient_sq > 0.0 {
            f * e_i.residual / e_i.gradient_sq.sqrt()
        } else {
            0.0
        };
    }
}

/// Huber loss and IRLS weight of a residual.
fn huber(r: f64, delta: f64) -> (f64, f64) {
    let a = r.abs();
    if a <= delta {
        (0.5 * r * r, 1.0)
    } else {
        (delta * (a - 0.5 * delta), delta / a)
    }
}

fn cost_of(res: &[f64], delta: f64) -> f64 {
    res.iter().map(|&r| huber(r, delta).0).sum()
}

/// Refines (f, R, t) from the search's estimate; `None` when it does not lower the cost or
/// leaves `[min_focal_px, max_focal_px]` (the searched range: outside it the grid's
/// answer, on its bound, is kept and QANet sees the bound).
pub(crate) fn refine_pose(
    pts: &CentredMatches,
    focal_px: f64,
    cam2_from_cam1: &RigidTransform,
    min_focal_px: f64,
    max_focal_px: f64,
    options: &PoseRefinementOptions,
) -> Option<RefinedPose> {
    let n = pts.len();
    let t_norm = cam2_from_cam1.translation.norm();
    if n < 8 || t_norm == 0.0 || !t_norm.is_finite() {
        return None;
    }
    let delta = options.huber_px;
    let mut model = Model {
        rotation: cam2_from_cam1.rotation,
        translation: cam2_from_cam1.translation / t_norm,
        focal_px,
    };
    let mut res = vec![0.0; n];
    residuals(&model, pts, &mut res);
    let start_cost = cost_of(&res, delta);
    let mut cost = start_cost;
    let mut probe = vec![0.0; n];
    let mut jac = vec![[0.0f64; 6]; n];
    let mut lambda = 1e-3;
    // Forward differences: rotation and tangent steps in radians, focal in ln f.
    const H: f64 = 1e-7;
    for _ in 0..options.max_iterations {
        for k in 0..6 {
            let mut step = Vector6::zeros();
            step[k] = H;
            residuals(&model.moved(&step), pts, &mut probe);
            for (row, (&p, &r)) in jac.iter_mut().zip(probe.iter().zip(&res)) {
                row[k] = (p - r) / H;
            }
        }
        let mut jtj = Matrix6::zeros();
        let mut jtr = Vector6::zeros();
        for (row, &r) in jac.iter().zip(&res) {
            let w = huber(r, delta).1;
            let j = Vector6::from_row_slice(row);
            jtj += j * j.transpose() * w;
            jtr += j * (w * r);
        }
        let max_diag = (0..6).map(|k| jtj[(k, k)]).fold(0.0f64, f64::max);
        if !(max_diag > 0.0 && max_diag.is_finite()) {
            break;
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut damped = jtj;
            for k in 0..6 {
                damped[(k, k)] += lambda * (jtj[(k, k)] + 1e-9 * max_diag);
            }
            let Some(step) = damped.cholesky().map(|c| c.solve(&-jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = model.moved(&step);
            residuals(&candidate, pts, &mut probe);
            let candidate_cost = cost_of(&probe, delta);
            if candidate_cost < cost {
                let relative_gain = (cost - candidate_cost) / cost.max(1e-300);
                model = candidate;
                std::mem::swap(&mut res, &mut probe);
                cost = candidate_cost;
                lambda = (lambda * 0.1).max(1e-12);
                improved = relative_gain > 1e-10;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let in_range = model.focal_px >= min_focal_px && model.focal_px <= max_focal_px;
    if !(cost < start_cost && in_range && model.focal_px.is_finite()) {
        return None;
    }
    let cam2_from_cam1 = RigidTransform {
        rotation: model.rotation,
        translation: model.translation,
    };
    Some(RefinedPose {
        focal_px: model.focal_px,
        cam2_from_cam1,
        essential: model.essential(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{SceneOptions, SyntheticScene};
    use crate::types::rotation_angle_between_rad;

    /// A scene without outliers (the refinement only ever sees matches near F).
    fn scene(num_matches: usize, noise_px: f64, seed: u64) -> SyntheticScene {
        SyntheticScene::generate(SceneOptions {
            num_matches,
            outlier_ratio: 0.0,
            noise_px,
            seed,
            ..Default::default()
        })
    }

    fn centred(scene: &SyntheticScene) -> CentredMatches {
        let inliers: Vec<usize> = (0..scene.matches.len()).filter(|&i| !scene.is_outlier[i]).collect();
        CentredMatches::new(&scene.matches, &inliers, scene.options.size)
    }

    fn perturbed(pose: &RigidTransform, angle_rad: f64) -> RigidTransform {
        let r = *Rotation3::new(Vector3::new(angle_rad, -0.5 * angle_rad, 0.3 * angle_rad)).matrix();
        RigidTransform {
            rotation: r * pose.rotation,
            translation: (pose.translation + Vector3::new(0.0, angle_rad, -angle_rad)).normalize(),
        }
    }

    #[test]
    fn exact_matches_recover_the_true_model_from_a_perturbed_start() {
        let scene = scene(300, 0.0, 4);
        let pts = centred(&scene);
        let truth = scene.cam2_from_cam1;
        let start = perturbed(&truth, 2e-3);
        let r = refine_pose(&pts, scene.focal_px * 1.03, &start, 1.0, 1e5, &Default::default()).expect("refined");
        assert!(
            (r.focal_px / scene.focal_px - 1.0).abs() < 1e-6,
            "{} vs {}",
            r.focal_px,
            scene.focal_px
        );
        assert!(rotation_angle_between_rad(&r.cam2_from_cam1.rotation, &truth.rotation) < 1e-7);
        let t = truth.translation.normalize();
        assert!(
            (r.cam2_from_cam1.translation - t).norm() < 1e-6,
            "the sign of t is kept"
        );
    }

    #[test]
    fn refinement_lowers_pose_and_focal_error_under_noise() {
        // Over several noisy scenes, refining the true model's perturbation must land closer
        // to the truth than the start on the median (a no-op or a wrong gradient fails this).
        let mut before = Vec::new();
        let mut after = Vec::new();
        for seed in 0..8 {
            let scene = scene(600, 0.5, seed);
            let pts = centred(&scene);
            let start = perturbed(&scene.cam2_from_cam1, 3e-3);
            let f0 = scene.focal_px * 1.05;
            let r = refine_pose(&pts, f0, &start, 1.0, 1e5, &Default::default()).expect("refined");
            before.push(rotation_angle_between_rad(
                &start.rotation,
                &scene.cam2_from_cam1.rotation,
            ));
            after.push(rotation_angle_between_rad(
                &r.cam2_from_cam1.rotation,
                &scene.cam2_from_cam1.rotation,
            ));
            assert!(
                (r.focal_px / scene.focal_px - 1.0).abs() < 0.04,
                "seed {seed}: focal {} vs {}",
                r.focal_px,
                scene.focal_px
            );
        }
        before.sort_by(f64::total_cmp);
        after.sort_by(f64::total_cmp);
        assert!(
            after[4] < 0.3 * before[4],
            "median rotation error {} → {}",
            before[4],
            after[4]
        );
    }

    #[test]
    fn a_focal_range_it_would_leave_returns_none() {
        let scene = scene(200, 0.0, 2);
        let pts = centred(&scene);
        let f = scene.focal_px;
        // The true focal lies above the allowed range: the refinement heads there and is refused.
        let r = refine_pose(
            &pts,
            0.9 * f,
            &scene.cam2_from_cam1,
            0.5 * f,
            0.95 * f,
            &Default::default(),
        );
        assert!(r.is_none());
    }
}
