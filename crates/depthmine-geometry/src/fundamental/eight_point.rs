//! Normalised (and optionally weighted) eight-point solver for the
//! fundamental matrix, with rank-2 enforcement.

use nalgebra::{Matrix3, Point2, SMatrix, SymmetricEigen, Vector3, SVD};

use super::normalization::{denormalize_fundamental, Normalization};

/// Row of the linear system `a · vec(F) = 0` for normalised points (row-major vec(F)).
#[inline]
pub(crate) fn epipolar_row(p1: &Point2<f64>, p2: &Point2<f64>) -> [f64; 9] {
    [
        p2.x * p1.x,
        p2.x * p1.y,
        p2.x,
        p2.y * p1.x,
        p2.y * p1.y,
        p2.y,
        p1.x,
        p1.y,
        1.0,
    ]
}

/// Adds `weight · rowᵀ row` to the 9×9 normal matrix (upper triangle only; mirrored later).
#[inline]
pub(crate) fn accumulate(normal: &mut SMatrix<f64, 9, 9>, row: &[f64; 9], weight: f64) {
    for i in 0..9 {
        let wi = weight * row[i];
        for j in i..9 {
            normal[(i, j)] += wi * row[j];
        }
    }
}

pub(crate) fn mirror_upper(normal: &mut SMatrix<f64, 9, 9>) {
    for i in 0..9 {
        for j in 0..i {
            normal[(i, j)] = normal[(j, i)];
        }
    }
}

/// Eigenvectors of the symmetric 9×9 `normal`, sorted by ascending eigenvalue.
pub(crate) fn sorted_eigenvectors(normal: SMatrix<f64, 9, 9>) -> Vec<(f64, [f64; 9])> {
    let eig = SymmetricEigen::new(normal);
    let mut pairs: Vec<(f64, [f64; 9])> = (0..9)
        .map(|k| {
            let col = eig.eigenvectors.column(k);
            let mut v = [0.0; 9];
            for (dst, src) in v.iter_mut().zip(col.iter()) {
                *dst = *src;
            }
            (eig.eigenvalues[k], v)
        })
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    pairs
}

pub(crate) fn matrix_from_vec(v: &[f64; 9]) -> Matrix3<f64> {
    Matrix3::new(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8])
}

/// Closest rank-2 matrix in Frobenius norm.
pub fn enforce_rank2(m: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = SVD::new(*m, true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => {
            let mut s = svd.singular_values;
            // nalgebra sorts singular values in descending order.
            s[2] = 0.0;
            u * Matrix3::from_diagonal(&Vector3::new(s[0], s[1], s[2])) * v_t
        }
        _ => *m,
    }
}

/// Fundamental matrix (pixel coordinates, unit Frobenius norm, rank 2) from ≥ 8 correspondences,
/// each weighted by `weights[i]` (all ones for the classic eight-point algorithm).
/// Returns `None` for fewer than 8 points or a degenerate configuration.
pub fn eight_point_weighted(
    points1: &[Point2<f64>],
    points2: &[Point2<f64>],
    weights: Option<&[f64]>,
) -> Option<Matrix3<f64>> {
    let n = points1.len();
    if n < 8 || points2.len() != n {
        return None;
    }
    let norm1 = Normalization::fit(points1.iter());
    let norm2 = Normalization::fit(points2.iter());
    let mut normal = SMatrix::<f64, 9, 9>::zeros();
    for i in 0..n {
        let w = weights.map_or(1.0, |w| w[i]);
        if w <= 0.0 {
            continue;
        }
        let row = epipolar_row(&norm1.apply(&points1[i]), &norm2.apply(&points2[i]));
        accumulate(&mut normal, &row, w);
    }
    mirror_upper(&mut normal);
    solve_from_normal(normal, &norm1, &norm2)
}

/// Classic normalised eight-point algorithm.
pub fn eight_point(points1: &[Point2<f64>], points2: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    eight_point_weighted(points1, points2, None)
}

pub(crate) fn solve_from_normal(
    normal: SMatrix<f64, 9, 9>,
    norm1: &Normalization,
    norm2: &Normalization,
) -> Option<Matrix3<f64>> {
    if !normal.iter().all(|v| v.is_finite()) {
        return None;
    }
    let pairs = sorted_eigenvectors(normal);
    let f_norm = enforce_rank2(&matrix_from_vec(&pairs[0].1));
    let f = denormalize_fundamental(&f_norm, norm1, norm2);
    (f.iter().all(|v| v.is_finite()) && f.norm() > 0.0).then_some(f)
}
