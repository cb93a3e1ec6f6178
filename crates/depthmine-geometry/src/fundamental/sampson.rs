//! Sampson distance: the first-order approximation of the geometric distance
//! (in pixels) of a correspondence from the epipolar constraint `x2ᵀ F x1 = 0`.

use nalgebra::{Matrix3, Point2};

/// The algebraic residual `x2ᵀ F x1` of a correspondence and the squared norm of its gradient
/// in the four pixel coordinates: the Sampson distance² is `residual² / gradient_sq`, and
/// `1 / gradient_sq` is the weight that turns the algebraic error into it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EpipolarResidual {
    pub residual: f64,
    pub gradient_sq: f64,
}

#[inline]
pub(crate) fn epipolar_residual(f: &Matrix3<f64>, x1: &Point2<f64>, x2: &Point2<f64>) -> EpipolarResidual {
    // Epipolar line of x1 in image 2 (F x1) and of x2 in image 1 (Fᵀ x2).
    let l2x = f[(0, 0)] * x1.x + f[(0, 1)] * x1.y + f[(0, 2)];
    let l2y = f[(1, 0)] * x1.x + f[(1, 1)] * x1.y + f[(1, 2)];
    let l2z = f[(2, 0)] * x1.x + f[(2, 1)] * x1.y + f[(2, 2)];
    let l1x = f[(0, 0)] * x2.x + f[(1, 0)] * x2.y + f[(2, 0)];
    let l1y = f[(0, 1)] * x2.x + f[(1, 1)] * x2.y + f[(2, 1)];
    EpipolarResidual {
        residual: x2.x * l2x + x2.y * l2y + l2z,
        gradient_sq: l2x * l2x + l2y * l2y + l1x * l1x + l1y * l1y,
    }
}

/// Squared Sampson distance (px²) of the correspondence `x1 ↔ x2` under `fundamental`.
#[inline]
pub fn sampson_distance_sq(fundamental: &Matrix3<f64>, x1: &Point2<f64>, x2: &Point2<f64>) -> f64 {
    let EpipolarResidual {
        residual,
        gradient_sq: denom,
    } = epipolar_residual(fundamental, x1, x2);
    if denom > 0.0 {
        residual * residual / denom
    } else if residual == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

/// Sampson distance in pixels.
#[inline]
pub fn sampson_distance(fundamental: &Matrix3<f64>, x1: &Point2<f64>, x2: &Point2<f64>) -> f64 {
    sampson_distance_sq(fundamental, x1, x2).sqrt()
}

/// Moves `x1`, `x2` onto (nearly onto) the epipolar constraint of `fundamental` by
/// `iterations` Sampson corrections; two corrections are within numerical noise of
/// the optimal (Hartley–Sturm) correction for sub-pixel residuals.
pub fn sampson_correct(
    fundamental: &Matrix3<f64>,
    x1: &Point2<f64>,
    x2: &Point2<f64>,
    iterations: usize,
) -> (Point2<f64>, Point2<f64>) {
    let f = fundamental;
    let (mut c1, mut c2) = (*x1, *x2);
    for _ in 0..iterations {
        let l2x = f[(0, 0)] * c1.x + f[(0, 1)] * c1.y + f[(0, 2)];
        let l2y = f[(1, 0)] * c1.x + f[(1, 1)] * c1.y + f[(1, 2)];
        let l2z = f[(2, 0)] * c1.x + f[(2, 1)] * c1.y + f[(2, 2)];
        let l1x = f[(0, 0)] * c2.x + f[(1, 0)] * c2.y + f[(2, 0)];
        let l1y = f[(0, 1)] * c2.x + f[(1, 1)] * c2.y + f[(2, 1)];
        let residual = c2.x * l2x + c2.y * l2y + l2z;
        let denom = l2x * l2x + l2y * l2y + l1x * l1x + l1y * l1y;
        if denom <= 0.0 {
            break;
        }
        // Linearise around the current points but measure the step from the observations,
        // so the iteration converges to the constrained nearest point.
        let d1 = Point2::new(c1.x - x1.x, c1.y - x1.y);
        let d2 = Point2::new(c2.x - x2.x, c2.y - x2.y);
        let lin = residual - (l1x * d1.x + l1y * d1.y + l2x * d2.x + l2y * d2.y);
        let lambda = lin / denom;
        c1 = Point2::new(x1.x - lambda * l1x, x1.y - lambda * l1y);
        c2 = Point2::new(x2.x - lambda * l2x, x2.y - lambda * l2y);
    }
    (c1, c2)
}
