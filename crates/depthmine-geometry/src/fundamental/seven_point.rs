//! Seven-point minimal solver: the two-dimensional null space of the 7×9
//! epipolar system, then the real roots of det(α·F1 + (1 − α)·F2) = 0.
//! Gives one or three fundamental matrices.

use nalgebra::{Matrix3, Point2};

use super::eight_point::{epipolar_row, matrix_from_vec};
use super::normalization::{denormalize_fundamental, Normalization};

/// Up to three fundamental matrices (pixel coordinates, unit norm) through 7 correspondences,
/// given already normalised points and their normalisations.
pub(crate) fn seven_point_normalized(
    normalized1: &[Point2<f64>; 7],
    normalized2: &[Point2<f64>; 7],
    norm1: &Normalization,
    norm2: &Normalization,
    out: &mut Vec<Matrix3<f64>>,
) {
    let mut a = [[0.0f64; 9]; 7];
    for i in 0..7 {
        a[i] = epipolar_row(&normalized1[i], &normalized2[i]);
    }
    let Some((f1, f2)) = null_space_7x9(a) else { return };
    // det(α F1 + (1 − α) F2) is a cubic in α: recover it from four samples.
    let det_at = |alpha: f64| (f1 * alpha + f2 * (1.0 - alpha)).determinant();
    let d0 = det_at(0.0);
    let d1 = det_at(1.0);
    let dm1 = det_at(-1.0);
    let d2 = det_at(2.0);
    let c0 = d0;
    let c2 = (d1 + dm1) / 2.0 - c0;
    let s = (d1 - dm1) / 2.0;
    let u = d2 - c0 - 4.0 * c2;
    let c3 = (u - 2.0 * s) / 6.0;
    let c1 = s - c3;
    for alpha in real_cubic_roots(c3, c2, c1, c0) {
        let f_norm = f1 * alpha + f2 * (1.0 - alpha);
        let f = denormalize_fundamental(&f_norm, norm1, norm2);
        if f.iter().all(|v| v.is_finite()) && f.norm() > 0.0 {
            out.push(f);
        }
    }
}

/// Two vectors spanning the null space of a 7×9 matrix, by Gauss–Jordan elimination with
/// partial (row) pivoting, skipping columns without a usable pivot (an order of magnitude
/// cheaper than an SVD); `None` if the rank is below 7.
fn null_space_7x9(mut a: [[f64; 9]; 7]) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale.is_nan() || scale <= 0.0 || !scale.is_finite() {
        return None;
    }
    let tiny = 1e-10 * scale;
    let mut pivot_cols = [0usize; 7];
    let mut free_cols = [0usize; 2];
    let (mut rank, mut free) = (0usize, 0usize);
    for col in 0..9 {
        if rank == 7 {
            if free < 2 {
                free_cols[free] = col;
            }
            free += 1;
            continue;
        }
        let mut pr = rank;
        for r in rank + 1..7 {
            if a[r][col].abs() > a[pr][col].abs() {
                pr = r;
            }
        }
        if a[pr][col].abs() <= tiny {
            if free < 2 {
                free_cols[free] = col;
            }
            free += 1;
            continue;
        }
        a.swap(rank, pr);
        let inv = 1.0 / a[rank][col];
        for v in a[rank][col..].iter_mut() {
            *v *= inv;
        }
        let pivot_row = a[rank];
        for (r, row) in a.iter_mut().enumerate() {
            if r != rank {
                let factor = row[col];
                if factor != 0.0 {
                    for c in col..9 {
                        row[c] -= factor * pivot_row[c];
                    }
                }
            }
        }
        pivot_cols[rank] = col;
        rank += 1;
    }
    if rank < 7 || free != 2 {
        return None;
    }
    // Reduced row echelon form: x[pivot_r] = −Σ a[r][free] x[free].
    let basis = |k: usize| {
        let mut v = [0.0; 9];
        v[free_cols[k]] = 1.0;
        for r in 0..7 {
            v[pivot_cols[r]] = -a[r][free_cols[k]];
        }
        let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        v.map(|x| x / n)
    };
    Some((matrix_from_vec(&basis(0)), matrix_from_vec(&basis(1))))
}

/// Seven-point solver on pixel coordinates (normalises internally).
pub fn seven_point(points1: &[Point2<f64>; 7], points2: &[Point2<f64>; 7]) -> Vec<Matrix3<f64>> {
    let norm1 = Normalization::fit(points1.iter());
    let norm2 = Normalization::fit(points2.iter());
    let n1 = points1.map(|p| norm1.apply(&p));
    let n2 = points2.map(|p| norm2.apply(&p));
    let mut out = Vec::with_capacity(3);
    seven_point_normalized(&n1, &n2, &norm1, &norm2, &mut out);
    out
}

/// Real roots of `a·x³ + b·x² + c·x + d`, each polished by Newton steps.
pub fn real_cubic_roots(a: f64, b: f64, c: f64, d: f64) -> Vec<f64> {
    let scale = a.abs().max(b.abs()).max(c.abs()).max(d.abs());
    if scale == 0.0 || !scale.is_finite() {
        return Vec::new();
    }
    let (a, b, c, d) = (a / scale, b / scale, c / scale, d / scale);
    let mut roots = Vec::with_capacity(3);
    if a.abs() < 1e-12 {
        // Degenerates to a quadratic (or linear) equation.
        if b.abs() < 1e-12 {
            if c.abs() > 1e-12 {
                roots.push(-d / c);
            }
        } else {
            let disc = c * c - 4.0 * b * d;
            if disc >= 0.0 {
                let q = -0.5 * (c + c.signum() * disc.sqrt());
                if q != 0.0 {
                    roots.push(d / q);
                }
                roots.push(q / b);
            }
        }
    } else {
        // Depressed cubic t³ + p t + q with x = t − b/(3a).
        let (b, c, d) = (b / a, c / a, d / a);
        let shift = b / 3.0;
        let p = c - b * b / 3.0;
        let q = 2.0 * b * b * b / 27.0 - b * c / 3.0 + d;
        let disc = q * q / 4.0 + p * p * p / 27.0;
        if disc > 0.0 {
            let sq = disc.sqrt();
            let t = (-q / 2.0 + sq).cbrt() + (-q / 2.0 - sq).cbrt();
            roots.push(t - shift);
        } else {
            let r = (-p / 3.0).max(0.0).sqrt();
            if r == 0.0 {
                roots.push(-shift);
            } else {
                let cos_arg = ((-q / 2.0) / (r * r * r)).clamp(-1.0, 1.0);
                let phi = cos_arg.acos();
                for k in 0..3 {
                    let t = 2.0 * r * ((phi + 2.0 * std::f64::consts::PI * f64::from(k)) / 3.0).cos();
                    roots.push(t - shift);
                }
            }
        }
        for x in roots.iter_mut() {
            for _ in 0..2 {
                let f = ((*x + b) * *x + c) * *x + d;
                let df = (3.0 * *x + 2.0 * b) * *x + c;
                if df.abs() > 1e-14 {
                    *x -= f / df;
                }
            }
        }
    }
    roots.retain(|r| r.is_finite());
    roots
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_space_vectors_annihilate_the_rows() {
        let mut a = [[0.0; 9]; 7];
        for (r, row) in a.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                // A fixed pseudo-random matrix (rank 7).
                let h = ((r * 9 + c) as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
                *v = ((h ^ (h >> 29)) % 10_007) as f64 / 5_003.5 - 1.0;
            }
        }
        let (f1, f2) = null_space_7x9(a).expect("rank 7");
        for f in [f1, f2] {
            let v: Vec<f64> = f.transpose().iter().copied().collect();
            for row in &a {
                let dot: f64 = row.iter().zip(&v).map(|(x, y)| x * y).sum();
                assert!(dot.abs() < 1e-12, "{dot}");
            }
        }
        assert!((f1 - f2).norm() > 0.1);
    }

    #[test]
    fn cubic_roots_match_known_polynomials() {
        // (x − 1)(x − 2)(x + 3) = x³ − 7x + 6
        let mut r = real_cubic_roots(1.0, 0.0, -7.0, 6.0);
        r.sort_by(f64::total_cmp);
        assert_eq!(r.len(), 3);
        for (got, want) in r.iter().zip([-3.0, 1.0, 2.0]) {
            assert!((got - want).abs() < 1e-10, "{got} vs {want}");
        }
        // x³ + x + 1: one real root ≈ −0.6823278
        let r = real_cubic_roots(2.0, 0.0, 2.0, 2.0);
        assert_eq!(r.len(), 1);
        assert!((r[0] + 0.682_327_803_828_019_3).abs() < 1e-10);
        // Quadratic fallback: 2x² − 8 = 0
        let mut r = real_cubic_roots(0.0, 2.0, 0.0, -8.0);
        r.sort_by(f64::total_cmp);
        assert_eq!(r.len(), 2);
        assert!((r[0] + 2.0).abs() < 1e-12 && (r[1] - 2.0).abs() < 1e-12);
    }
}
