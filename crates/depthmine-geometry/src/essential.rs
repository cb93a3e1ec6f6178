//! Essential matrices for a shared focal length: E = Kᵀ F K, projection onto
//! the essential manifold, and the four-fold (R, t) decomposition.

use nalgebra::{Matrix3, Vector3, SVD};

use crate::types::{ImageSize, RigidTransform};

/// Calibration of a pinhole camera with square pixels, zero skew and a centred principal point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentredIntrinsics {
    /// Focal length, pixels.
    pub focal_px: f64,
    /// Principal point x, pixels.
    pub principal_x_px: f64,
    /// Principal point y, pixels.
    pub principal_y_px: f64,
}

impl CentredIntrinsics {
    /// The intrinsics of a centred principal point for `size`.
    pub fn new(focal_px: f64, size: ImageSize) -> Self {
        let pp = size.principal_point();
        Self {
            focal_px,
            principal_x_px: pp.x,
            principal_y_px: pp.y,
        }
    }

    /// K, mapping normalised camera coordinates to pixels.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.focal_px,
            0.0,
            self.principal_x_px,
            0.0,
            self.focal_px,
            self.principal_y_px,
            0.0,
            0.0,
            1.0,
        )
    }
}

/// E = Kᵀ F K (unit Frobenius norm), not yet projected onto the essential manifold.
pub fn essential_from_fundamental(fundamental: &Matrix3<f64>, intrinsics: &CentredIntrinsics) -> Matrix3<f64> {
    let k = intrinsics.matrix();
    let e = k.transpose() * fundamental * k;
    let n = e.norm();
    if n > 0.0 {
        e / n
    } else {
        e
    }
}

/// The closest essential matrix (singular values 1, 1, 0) with its SVD factors, both proper rotations.
#[derive(Debug, Clone, Copy)]
pub struct ProjectedEssential {
    /// E, projected onto the essential manifold.
    pub essential: Matrix3<f64>,
    u: Matrix3<f64>,
    v_t: Matrix3<f64>,
}

/// Projects `e` onto the essential manifold; `None` if the SVD fails or `e` is zero.
pub fn project_to_essential(e: &Matrix3<f64>) -> Option<ProjectedEssential> {
    let svd = SVD::new(*e, true, true);
    let (mut u, mut v_t) = (svd.u?, svd.v_t?);
    let s = svd.singular_values;
    if s[0].is_nan() || s[0] <= 0.0 {
        return None;
    }
    // Make U and V proper rotations; flipping the third singular vector is free since σ3 = 0.
    if u.determinant() < 0.0 {
        u.column_mut(2).neg_mut();
    }
    if v_t.determinant() < 0.0 {
        v_t.row_mut(2).neg_mut();
    }
    let essential = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0)) * v_t;
    Some(ProjectedEssential { essential, u, v_t })
}

impl ProjectedEssential {
    /// The four `cam2_from_cam1` poses consistent with E (‖t‖ = 1).
    pub fn candidate_poses(&self) -> [RigidTransform; 4] {
        let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let r1 = self.u * w * self.v_t;
        let r2 = self.u * w.transpose() * self.v_t;
        let t: Vector3<f64> = self.u.column(2).into();
        [
            RigidTransform {
                rotation: r1,
                translation: t,
            },
            RigidTransform {
                rotation: r1,
                translation: -t,
            },
            RigidTransform {
                rotation: r2,
                translation: t,
            },
            RigidTransform {
                rotation: r2,
                translation: -t,
            },
        ]
    }
}

/// `[t]ₓ`, so that `skew(t) · v = t × v`.
pub fn skew(t: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -t.z, t.y, t.z, 0.0, -t.x, -t.y, t.x, 0.0)
}

/// E of a pose: `[t]ₓ R`.
pub fn essential_from_pose(cam2_from_cam1: &RigidTransform) -> Matrix3<f64> {
    skew(&cam2_from_cam1.translation) * cam2_from_cam1.rotation
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::rotation_angle_between_rad;
    use nalgebra::{Rotation3, Unit};

    #[test]
    fn decomposition_contains_the_true_pose() {
        let rotation = *Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::new(0.3, -1.0, 0.2)), 0.4).matrix();
        let translation = Vector3::new(0.5, 0.1, -0.3).normalize();
        let pose = RigidTransform { rotation, translation };
        let e = essential_from_pose(&pose) * 3.7;
        let projected = project_to_essential(&e).expect("svd");
        let s = SVD::new(projected.essential, false, false).singular_values;
        let mut s: Vec<f64> = s.iter().copied().collect();
        s.sort_by(|a, b| b.total_cmp(a));
        assert!(
            (s[0] - 1.0).abs() < 1e-9 && (s[1] - 1.0).abs() < 1e-9 && s[2].abs() < 1e-9,
            "{s:?}"
        );
        assert!(
            (projected.essential.normalize() - e.normalize()).norm() < 1e-9,
            "a true E is kept"
        );
        let found = projected.candidate_poses().iter().any(|c| {
            rotation_angle_between_rad(&c.rotation, &rotation) < 1e-9 && (c.translation - translation).norm() < 1e-9
        });
        assert!(found);
    }
}
