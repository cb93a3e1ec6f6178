//! Domain types shared by every stage of the two-view engine.
//!
//! Pixel convention (docs/architecture.md §3): (0, 0) is the centre of the top-left
//! pixel, x to the right, y down; the principal point is assumed at
//! ((w − 1)/2, (h − 1)/2).

use nalgebra::{Matrix3, Point2, Vector3};
use serde::{Deserialize, Serialize};

/// Size of an image in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImageSize {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

impl ImageSize {
    /// A size of `width × height` pixels.
    pub fn new(width: u32, height: u32) -> Self {
        Self { width, height }
    }

    /// The assumed principal point: the centre of the image in pixel coordinates.
    pub fn principal_point(&self) -> Point2<f64> {
        Point2::new(
            (f64::from(self.width) - 1.0) / 2.0,
            (f64::from(self.height) - 1.0) / 2.0,
        )
    }

    /// Focal length in pixels that gives the horizontal field of view `fov_rad`.
    pub fn focal_px_for_hfov(&self, fov_rad: f64) -> f64 {
        (f64::from(self.width) / 2.0) / (fov_rad / 2.0).tan()
    }

    /// Horizontal field of view (radians) of a camera with focal length `focal_px`.
    pub fn hfov_rad_for_focal(&self, focal_px: f64) -> f64 {
        2.0 * (f64::from(self.width) / 2.0 / focal_px).atan()
    }
}

/// One correspondence between frame 1 and frame 2, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// The point in image 1, pixels.
    pub point_in_image1: Point2<f64>,
    /// The corresponding point in image 2, pixels.
    pub point_in_image2: Point2<f64>,
}

impl Match {
    /// A match from `(x1, y1)` in image 1 to `(x2, y2)` in image 2, pixels.
    pub fn new(x1: f64, y1: f64, x2: f64, y2: f64) -> Self {
        Self {
            point_in_image1: Point2::new(x1, y1),
            point_in_image2: Point2::new(x2, y2),
        }
    }

    /// Whether every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.point_in_image1.iter().all(|v| v.is_finite()) && self.point_in_image2.iter().all(|v| v.is_finite())
    }
}

/// A rigid transform `target_from_source`: `x_target = rotation · x_source + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidTransform {
    /// Rotation (orthonormal, determinant +1).
    pub rotation: Matrix3<f64>,
    /// Translation.
    pub translation: Vector3<f64>,
}

impl RigidTransform {
    /// The identity.
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// `R · point + t`.
    pub fn transform_point(&self, point: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * point + self.translation
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Self {
        let rotation = self.rotation.transpose();
        Self {
            rotation,
            translation: -(rotation * self.translation),
        }
    }

    /// `self ∘ other`: first `other`, then `self` (`c_from_a = c_from_b.compose(&b_from_a)`).
    pub fn compose(&self, other: &Self) -> Self {
        Self {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }
}

/// Angle (radians) of the rotation `rotation_a · rotation_bᵀ`: the geodesic distance between two rotations.
pub fn rotation_angle_between_rad(rotation_a: &Matrix3<f64>, rotation_b: &Matrix3<f64>) -> f64 {
    let relative = rotation_a * rotation_b.transpose();
    let cos = ((relative.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    cos.acos()
}

/// Angle (radians) between two directions; 0 when either is the zero vector.
pub fn angle_between_rad(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let na = a.norm();
    let nb = b.norm();
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    (a.dot(b) / (na * nb)).clamp(-1.0, 1.0).acos()
}
