//! Hartley normalisation: translate points to their centroid and scale them
//! so the mean distance from it is √2, which keeps the linear solvers well
//! conditioned.

use nalgebra::{Matrix3, Point2};

/// A similarity `normalized_from_pixel` and its inverse, for one image.
#[derive(Debug, Clone, Copy)]
pub struct Normalization {
    /// The similarity taking pixels to normalised coordinates.
    pub normalized_from_pixel: Matrix3<f64>,
}

impl Normalization {
    /// Fits the normalisation to `points`; an empty or fully coincident set gives the identity scale.
    pub fn fit<'a>(points: impl Iterator<Item = &'a Point2<f64>> + Clone) -> Self {
        let mut count = 0usize;
        let (mut sx, mut sy) = (0.0, 0.0);
        for p in points.clone() {
            sx += p.x;
            sy += p.y;
            count += 1;
        }
        if count == 0 {
            return Self {
                normalized_from_pixel: Matrix3::identity(),
            };
        }
        let n = count as f64;
        let (cx, cy) = (sx / n, sy / n);
        let mean_dist = points
            .map(|p| ((p.x - cx).powi(2) + (p.y - cy).powi(2)).sqrt())
            .sum::<f64>()
            / n;
        let scale = if mean_dist > 1e-12 {
            std::f64::consts::SQRT_2 / mean_dist
        } else {
            1.0
        };
        Self {
            normalized_from_pixel: Matrix3::new(scale, 0.0, -scale * cx, 0.0, scale, -scale * cy, 0.0, 0.0, 1.0),
        }
    }

    /// Normalises one point.
    pub fn apply(&self, p: &Point2<f64>) -> Point2<f64> {
        let m = &self.normalized_from_pixel;
        Point2::new(m[(0, 0)] * p.x + m[(0, 2)], m[(1, 1)] * p.y + m[(1, 2)])
    }
}

/// Turns a fundamental matrix estimated between normalised points back into pixel coordinates.
pub fn denormalize_fundamental(
    fundamental_normalized: &Matrix3<f64>,
    norm1: &Normalization,
    norm2: &Normalization,
) -> Matrix3<f64> {
    let f = norm2.normalized_from_pixel.transpose() * fundamental_normalized * norm1.normalized_from_pixel;
    scale_to_unit_frobenius(&f)
}

/// Scales a matrix to unit Frobenius norm (F and E are defined up to scale); zero stays zero.
pub fn scale_to_unit_frobenius(m: &Matrix3<f64>) -> Matrix3<f64> {
    let n = m.norm();
    if n > 0.0 {
        m / n
    } else {
        *m
    }
}
