//! Exact nearest-neighbour matching of two images' features: Lowe's ratio
//! test, a cap on the descriptor distance and the mutual (cross) check.
//!
//! Descriptors have unit L2 norm, so ‖a − b‖² = 2 − 2·a·b and all distances
//! come from one matrix product A·Bᵀ (nalgebra's f32 GEMM, SIMD through
//! matrixmultiply), computed in row blocks on the rayon pool. One product
//! gives both directions: per row the best and second best (ratio test), per
//! column the best (mutual check). On the Motorcycle pair (~2600 keypoints
//! each) this is several times faster than OpenCV's BFMatcher run both ways
//! (see docs/benchmarks.md).

use nalgebra::DMatrix;
use rayon::prelude::*;

use crate::error::FeatureError;
use crate::features::{Features, DESCRIPTOR_LEN};
use crate::options::MatchOptions;

/// One match between keypoint `index1` of image 1 and `index2` of image 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureMatch {
    /// Keypoint index in the first image.
    pub index1: usize,
    /// Keypoint index in the second image.
    pub index2: usize,
    /// L2 distance between the unit-norm descriptors.
    pub distance: f32,
}

/// Rows of A per block: bounds memory to BLOCK_ROWS × n2 floats and feeds the thread pool.
const BLOCK_ROWS: usize = 256;

/// Per row of `a`: best (index, dot) and second-best dot; per row of `b`: the best row of `a`.
struct Nearest {
    row_best: Vec<(usize, f32)>,
    row_second: Vec<f32>,
    cols: Vec<(usize, f32)>,
}

/// Dot products of every descriptor pair, reduced to [`Nearest`]. The reductions are
/// branch-free over contiguous columns of the product, so they vectorise.
fn nearest(a: &Features, b: &Features) -> Nearest {
    let (n1, n2) = (a.len(), b.len());
    let bt = DMatrix::from_column_slice(DESCRIPTOR_LEN, n2, &b.descriptors); // columns = b's rows
    let blocks: Vec<Nearest> = (0..n1.div_ceil(BLOCK_ROWS))
        .into_par_iter()
        .map(|blk| {
            let start = blk * BLOCK_ROWS;
            let rows = BLOCK_ROWS.min(n1 - start);
            let ab = DMatrix::from_row_slice(
                rows,
                DESCRIPTOR_LEN,
                &a.descriptors[start * DESCRIPTOR_LEN..(start + rows) * DESCRIPTOR_LEN],
            );
            let dots = ab * &bt; // rows × n2, column-major: column j = dots of b's row j
            pulp::Arch::new().dispatch(ReduceBlock {
                dots: dots.as_slice(),
                rows,
                start,
            })
        })
        .collect();
    let mut row_best = Vec::with_capacity(n1);
    let mut row_second = Vec::with_capacity(n1);
    let mut cols = vec![(usize::MAX, f32::NEG_INFINITY); n2];
    for block in blocks {
        row_best.extend(block.row_best);
        row_second.extend(block.row_second);
        for (c, cand) in cols.iter_mut().zip(block.cols) {
            // Strictly greater keeps the earliest row on ties: the same answer as one pass.
            if cand.1 > c.1 {
                *c = cand;
            }
        }
    }
    Nearest {
        row_best,
        row_second,
        cols,
    }
}

/// One block of the product (`rows` rows of A from `start`, column-major) reduced to
/// [`Nearest`], under [`pulp`]'s run-time dispatch: compiled once per instruction set (AVX2
/// selects where the CPU has them instead of SSE2's and/andnot/or) with the same
/// comparisons in the same order, so the answer does not depend on the CPU.
struct ReduceBlock<'a> {
    dots: &'a [f32],
    rows: usize,
    start: usize,
}

impl pulp::WithSimd for ReduceBlock<'_> {
    type Output = Nearest;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Nearest {
        let (rows, start) = (self.rows, self.start);
        let mut best = vec![f32::NEG_INFINITY; rows];
        let mut best_idx = vec![u32::MAX; rows];
        let mut second = vec![f32::NEG_INFINITY; rows];
        let mut cols = Vec::with_capacity(self.dots.len() / rows.max(1));
        for (j, column) in self.dots.chunks_exact(rows).enumerate() {
            let jj = j as u32;
            // Zipped slices of one length, every value read and written back whatever the
            // comparison says: no bounds check, branch or masked store is left in the loop, so
            // it vectorises into plain loads, compares, blends and stores.
            let lanes = column
                .iter()
                .zip(best.iter_mut())
                .zip(second.iter_mut())
                .zip(best_idx.iter_mut());
            for (((&d, b), s), i) in lanes {
                let (old_best, old_second, old_index) = (*b, *s, *i);
                let better = d > old_best;
                // Dots are finite, so this is `old_second.max(d)`.
                let runner_up = if d > old_second { d } else { old_second };
                *s = blend(better, old_best, runner_up);
                *i = if better { jj } else { old_index };
                *b = blend(better, d, old_best);
            }
            let max = column_max(column);
            let arg = column.iter().position(|&d| d == max).unwrap_or(0);
            cols.push((start + arg, max));
        }
        Nearest {
            row_best: best_idx
                .iter()
                .zip(&best)
                .map(|(&j, &d)| (if j == u32::MAX { usize::MAX } else { j as usize }, d))
                .collect(),
            row_second: second,
            cols,
        }
    }
}

/// `if take_a { a } else { b }` as a bit mask, so the compiler cannot turn it into a store
/// that only some lanes make (a masked store is microcoded, and slow, on some CPUs).
#[inline(always)]
fn blend(take_a: bool, a: f32, b: f32) -> f32 {
    let mask = 0u32.wrapping_sub(u32::from(take_a));
    f32::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
}

/// Lanes of [`column_max`].
const MAX_LANES: usize = 8;

/// The largest dot of a column. In [`MAX_LANES`] running maxima, so it vectorises: a fold
/// over one float chains every comparison on the one before. Dots are finite, so the order in
/// which they are compared does not change the maximum.
#[inline(always)]
fn column_max(column: &[f32]) -> f32 {
    let mut lanes = [f32::NEG_INFINITY; MAX_LANES];
    let chunks = column.chunks_exact(MAX_LANES);
    let tail = chunks.remainder();
    for chunk in chunks {
        for (m, &d) in lanes.iter_mut().zip(chunk) {
            *m = if d > *m { d } else { *m };
        }
    }
    lanes
        .iter()
        .chain(tail)
        .fold(f32::NEG_INFINITY, |m, &d| if d > m { d } else { m })
}

fn distance_of_dot(dot: f32) -> f32 {
    (2.0 - 2.0 * dot).max(0.0).sqrt()
}

/// Matches `a` to `b`; the result is sorted by `index1` and deterministic.
pub fn match_features(a: &Features, b: &Features, options: &MatchOptions) -> Result<Vec<FeatureMatch>, FeatureError> {
    options.validate()?;
    if a.is_empty() || b.is_empty() {
        return Ok(Vec::new());
    }
    let Nearest {
        row_best,
        row_second,
        cols,
    } = nearest(a, b);
    let mut out = Vec::new();
    for (i, (&(j, dot), &second)) in row_best.iter().zip(&row_second).enumerate() {
        if j == usize::MAX {
            continue;
        }
        let d = distance_of_dot(dot);
        if d > options.max_distance {
            continue;
        }
        // A lone candidate (one keypoint in b) has no second neighbour and passes the ratio test.
        if second.is_finite() && d >= options.ratio * distance_of_dot(second) {
            continue;
        }
        if options.mutual_check && cols[j].0 != i {
            continue;
        }
        out.push(FeatureMatch {
            index1: i,
            index2: j,
            distance: d,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::{normalize_descriptor, Keypoint};

    fn features(descs: &[Vec<f32>]) -> Features {
        let kp = Keypoint {
            x: 0.0,
            y: 0.0,
            size: 1.0,
            angle_rad: 0.0,
            response: 1.0,
        };
        let mut flat = Vec::new();
        for d in descs {
            let mut d = d.clone();
            assert!(normalize_descriptor(&mut d, false));
            flat.extend(d);
        }
        Features {
            width: 32,
            height: 32,
            keypoints: vec![kp; descs.len()],
            descriptors: flat,
        }
    }

    /// A non-negative (like SIFT) pseudo-random descriptor from SplitMix64.
    fn pseudo_random(seed: usize) -> Vec<f32> {
        let mut state = seed as u64 * 0x2545_f491_4f6c_dd1d + 1;
        (0..DESCRIPTOR_LEN)
            .map(|_| {
                state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                ((z ^ (z >> 31)) >> 40) as f32
            })
            .collect()
    }

    /// The straightforward O(n1·n2) reference.
    fn brute_force(a: &Features, b: &Features, o: &MatchOptions) -> Vec<(usize, usize)> {
        let dist = |i: usize, j: usize| {
            a.descriptor(i)
                .iter()
                .zip(b.descriptor(j))
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f32>()
                .sqrt()
        };
        let nn = |i: usize| {
            (0..b.len())
                .min_by(|&x, &y| dist(i, x).total_cmp(&dist(i, y)))
                .expect("non-empty")
        };
        let nn_back = |j: usize| {
            (0..a.len())
                .min_by(|&x, &y| dist(x, j).total_cmp(&dist(y, j)))
                .expect("non-empty")
        };
        let mut out = Vec::new();
        for i in 0..a.len() {
            let j = nn(i);
            let d = dist(i, j);
            let second = (0..b.len())
                .filter(|&k| k != j)
                .map(|k| dist(i, k))
                .fold(f32::INFINITY, f32::min);
            if d <= o.max_distance && d < o.ratio * second && (!o.mutual_check || nn_back(j) == i) {
                out.push((i, j));
            }
        }
        out
    }

    #[test]
    fn agrees_with_brute_force_over_several_blocks() {
        // 600 queries (3 blocks) against 300 noisy copies of a subset plus distractors.
        let a = features(&(0..600).map(pseudo_random).collect::<Vec<_>>());
        let b = features(
            &(0..300)
                .map(|j| {
                    let mut d = pseudo_random(if j < 200 { j * 3 } else { 10_000 + j });
                    d[j % DESCRIPTOR_LEN] *= 1.05;
                    d
                })
                .collect::<Vec<_>>(),
        );
        for mutual_check in [true, false] {
            let o = MatchOptions {
                ratio: 0.9,
                max_distance: 2.0,
                mutual_check,
            };
            let got: Vec<(usize, usize)> = match_features(&a, &b, &o)
                .expect("ok")
                .iter()
                .map(|m| (m.index1, m.index2))
                .collect();
            let want = brute_force(&a, &b, &o);
            assert_eq!(got, want, "mutual_check {mutual_check}");
            assert!(got.len() >= 150);
        }
    }

    #[test]
    fn the_lane_wise_column_maximum_is_the_maximum() {
        for len in [1, 7, 8, 9, 31, 256] {
            for seed in 0..4 {
                let column: Vec<f32> = (0..len).map(|k| pseudo_random(seed * 1000 + k)[0]).collect();
                let want = column.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                assert_eq!(
                    column_max(&column).to_bits(),
                    want.to_bits(),
                    "{len} values, seed {seed}"
                );
            }
        }
        assert_eq!(blend(true, 1.5, -2.0), 1.5);
        assert_eq!(blend(false, 1.5, -2.0), -2.0);
    }

    #[test]
    fn empty_sides_give_no_matches() {
        let a = features(&[pseudo_random(1)]);
        let empty = Features {
            width: 32,
            height: 32,
            keypoints: vec![],
            descriptors: vec![],
        };
        assert!(match_features(&a, &empty, &MatchOptions::default())
            .expect("ok")
            .is_empty());
        assert!(match_features(&empty, &a, &MatchOptions::default())
            .expect("ok")
            .is_empty());
    }
}
