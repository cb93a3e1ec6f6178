//! Pinhole intrinsics as published with a data set (the principal point may be off-centre,
//! and fx, fy may differ); ground truth uses them as they are.

use nalgebra::{Point2, Vector3};

/// Pinhole intrinsics, pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinholeIntrinsics {
    /// Focal length along x.
    pub fx: f64,
    /// Focal length along y (negative where the layout's y axis points up, as ICL-NUIM's).
    pub fy: f64,
    /// Principal point x.
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
}

impl PinholeIntrinsics {
    /// Intrinsics from their four values.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64) -> Self {
        Self { fx, fy, cx, cy }
    }

    /// The 3-D point in camera coordinates at pixel (x, y) and depth z (along the optical axis).
    pub fn unproject(&self, pixel: &Point2<f64>, depth: f64) -> Vector3<f64> {
        Vector3::new(
            (pixel.x - self.cx) / self.fx * depth,
            (pixel.y - self.cy) / self.fy * depth,
            depth,
        )
    }

    /// Pixel of a point in camera coordinates (no check of the sign of z).
    pub fn project(&self, point_in_cam: &Vector3<f64>) -> Point2<f64> {
        Point2::new(
            self.cx + self.fx * point_in_cam.x / point_in_cam.z,
            self.cy + self.fy * point_in_cam.y / point_in_cam.z,
        )
    }
}
