//! Two-view triangulation in normalised camera coordinates: the observations
//! are first moved onto the epipolar constraint of E (two Sampson
//! corrections, close to the optimal correction), then the two rays are
//! intersected by the midpoint method, which is exact for corrected points.

use nalgebra::{Matrix3, Point2, Vector3};

use crate::fundamental::sampson_correct;
use crate::types::RigidTransform;

/// A triangulated point and what we know of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangulatedPoint {
    /// The point in camera-1 coordinates.
    pub point_in_cam1: Vector3<f64>,
    /// Its depth (z) in camera 1.
    pub depth_in_cam1: f64,
    /// Its depth (z) in camera 2.
    pub depth_in_cam2: f64,
    /// Angle at the point between the rays to the two camera centres (NaN unless asked for).
    pub tri_angle_rad: f64,
    /// Reprojection error in normalised units, averaged over the two views.
    pub reproj_error_normalized: f64,
    /// Both depths positive and finite.
    pub in_front: bool,
}

/// Triangulates the normalised observations `n1`, `n2` under `cam2_from_cam1` with essential matrix `essential`,
/// after `corrections` Sampson corrections; the triangulation angle (an `acos`) only `with_angle`.
pub fn triangulate_normalized(
    n1: &Point2<f64>,
    n2: &Point2<f64>,
    cam2_from_cam1: &RigidTransform,
    essential: &Matrix3<f64>,
    corrections: usize,
    with_angle: bool,
) -> TriangulatedPoint {
    let (c1, c2) = if corrections > 0 {
        sampson_correct(essential, n1, n2, corrections)
    } else {
        (*n1, *n2)
    };
    let r = &cam2_from_cam1.rotation;
    let rt = r.transpose();
    let centre2_in_cam1 = -(rt * cam2_from_cam1.translation);
    let d1 = Vector3::new(c1.x, c1.y, 1.0);
    let d2 = rt * Vector3::new(c2.x, c2.y, 1.0);
    // Least squares for λ1 d1 − λ2 d2 = centre2.
    let a11 = d1.dot(&d1);
    let a12 = d1.dot(&d2);
    let a22 = d2.dot(&d2);
    let b1 = d1.dot(&centre2_in_cam1);
    let b2 = d2.dot(&centre2_in_cam1);
    let det = a11 * a22 - a12 * a12;
    let behind = TriangulatedPoint {
        point_in_cam1: Vector3::repeat(f64::NAN),
        depth_in_cam1: f64::NAN,
        depth_in_cam2: f64::NAN,
        tri_angle_rad: 0.0,
        reproj_error_normalized: f64::INFINITY,
        in_front: false,
    };
    // Parallel rays: the point is at infinity and its depth is unknown.
    if det <= 1e-14 * a11 * a22 {
        return behind;
    }
    let lambda1 = (b1 * a22 - b2 * a12) / det;
    let lambda2 = (b1 * a12 - b2 * a11) / det;
    let on_ray1 = d1 * lambda1;
    let on_ray2 = centre2_in_cam1 + d2 * lambda2;
    let point_in_cam1 = (on_ray1 + on_ray2) * 0.5;
    let point_in_cam2 = cam2_from_cam1.transform_point(&point_in_cam1);
    let depth_in_cam1 = point_in_cam1.z;
    let depth_in_cam2 = point_in_cam2.z;
    let tri_angle_rad = if with_angle {
        crate::types::angle_between_rad(&-point_in_cam1, &(centre2_in_cam1 - point_in_cam1))
    } else {
        f64::NAN
    };
    let in_front = depth_in_cam1 > 0.0 && depth_in_cam2 > 0.0 && depth_in_cam1.is_finite() && depth_in_cam2.is_finite();
    let reproj_error_normalized = if in_front {
        let e1 = ((point_in_cam1.x / depth_in_cam1 - n1.x).powi(2) + (point_in_cam1.y / depth_in_cam1 - n1.y).powi(2))
            .sqrt();
        let e2 = ((point_in_cam2.x / depth_in_cam2 - n2.x).powi(2) + (point_in_cam2.y / depth_in_cam2 - n2.y).powi(2))
            .sqrt();
        0.5 * (e1 + e2)
    } else {
        f64::INFINITY
    };
    TriangulatedPoint {
        point_in_cam1,
        depth_in_cam1,
        depth_in_cam2,
        tri_angle_rad,
        reproj_error_normalized,
        in_front,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::essential::essential_from_pose;
    use nalgebra::{Rotation3, Unit};

    #[test]
    fn exact_observations_triangulate_exactly() {
        let rotation = *Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::new(0.1, 1.0, 0.0)), 0.2).matrix();
        let pose = RigidTransform {
            rotation,
            translation: Vector3::new(-1.0, 0.1, 0.2).normalize(),
        };
        let e = essential_from_pose(&pose);
        let x = Vector3::new(0.4, -0.3, 5.0);
        let x2 = pose.transform_point(&x);
        let n1 = Point2::new(x.x / x.z, x.y / x.z);
        let n2 = Point2::new(x2.x / x2.z, x2.y / x2.z);
        let p = triangulate_normalized(&n1, &n2, &pose, &e, 2, true);
        assert!(p.in_front);
        assert!((p.point_in_cam1 - x).norm() < 1e-9, "{:?}", p.point_in_cam1);
        assert!((p.depth_in_cam2 - x2.z).abs() < 1e-9);
        assert!(p.reproj_error_normalized < 1e-12);
        assert!(p.tri_angle_rad > 0.0);
    }

    #[test]
    fn point_behind_is_flagged() {
        let pose = RigidTransform {
            rotation: Matrix3::identity(),
            translation: Vector3::new(-1.0, 0.0, 0.0),
        };
        let e = essential_from_pose(&pose);
        // Disparity of the wrong sign ⇒ negative depth.
        let p = triangulate_normalized(&Point2::new(0.0, 0.0), &Point2::new(0.1, 0.0), &pose, &e, 2, true);
        assert!(!p.in_front);
        assert!(p.reproj_error_normalized.is_infinite());
    }
}
