//! Ground-truth quality of a reconstruction (docs/architecture.md §5, paper §4): for each
//! view, the fraction of point pairs with distinct GT depth whose
//! reconstructed depth order agrees with the GT order (a tie in reconstructed
//! depth disagrees); quality = the mean over the two views.
//!
//! Counted in O(n log n) like Kendall's τ: points sorted by GT depth, a
//! Fenwick tree over the ranks of the reconstructed depths counts, for each GT
//! group, the earlier (strictly nearer) points that are also strictly nearer in
//! the reconstruction.

/// Agreement of one view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrdinalAgreement {
    /// Pairs whose reconstructed order agrees with the GT order.
    pub agreeing: u64,
    /// Pairs with distinct GT depth.
    pub comparable: u64,
}

impl OrdinalAgreement {
    /// agreeing / comparable, `None` without comparable pairs.
    pub fn fraction(&self) -> Option<f64> {
        (self.comparable > 0).then(|| self.agreeing as f64 / self.comparable as f64)
    }
}

/// The quality of a reconstruction from both views.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GtQuality {
    /// Share of point pairs whose order agrees with the GT in view 1.
    pub q1: f64,
    /// The same in view 2.
    pub q2: f64,
    /// The mean of the two.
    pub mean: f64,
    /// Points with valid GT in each view.
    pub points1: usize,
    /// See `points1`.
    pub points2: usize,
}

fn valid_gt(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// Ordinal agreement of reconstructed depths `rec` with GT depths `gt` (same length; points
/// with invalid GT — 0, NaN, ∞ — are dropped; a non-finite reconstructed depth agrees with nothing).
pub fn ordinal_agreement(gt: &[f64], rec: &[f64]) -> OrdinalAgreement {
    assert_eq!(gt.len(), rec.len(), "one reconstructed depth per GT depth");
    let mut pts: Vec<(f64, f64)> = gt
        .iter()
        .zip(rec)
        .filter(|(g, _)| valid_gt(**g))
        .map(|(g, r)| (*g, *r))
        .collect();
    let n = pts.len() as u64;
    if n < 2 {
        return OrdinalAgreement {
            agreeing: 0,
            comparable: 0,
        };
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Ranks of the finite reconstructed depths (equal values share a rank).
    let mut finite: Vec<f64> = pts.iter().map(|p| p.1).filter(|r| r.is_finite()).collect();
    finite.sort_by(f64::total_cmp);
    finite.dedup();
    let rank = |r: f64| finite.partition_point(|&v| v < r); // 0-based; ties share
    let mut tree = vec![0u64; finite.len() + 1];
    let add = |tree: &mut Vec<u64>, mut i: usize| {
        i += 1;
        while i < tree.len() {
            tree[i] += 1;
            i += i & i.wrapping_neg();
        }
    };
    // Count of inserted ranks < r.
    let below = |tree: &Vec<u64>, r: usize| {
        let (mut i, mut s) = (r, 0u64);
        while i > 0 {
            s += tree[i];
            i -= i & i.wrapping_neg();
        }
        s
    };
    let mut agreeing = 0u64;
    let mut tied_pairs = 0u64;
    let mut start = 0;
    while start < pts.len() {
        let mut end = start + 1;
        while end < pts.len() && pts[end].0 == pts[start].0 {
            end += 1;
        }
        let group = (end - start) as u64;
        tied_pairs += group * (group - 1) / 2;
        for p in &pts[start..end] {
            if p.1.is_finite() {
                agreeing += below(&tree, rank(p.1));
            }
        }
        for p in &pts[start..end] {
            if p.1.is_finite() {
                add(&mut tree, rank(p.1));
            }
        }
        start = end;
    }
    OrdinalAgreement {
        agreeing,
        comparable: n * (n - 1) / 2 - tied_pairs,
    }
}

/// Quality of a reconstruction whose points have GT depths `gt1`, `gt2` (at their rounded
/// pixels in each view) and reconstructed depths `rec1`, `rec2`; `None` if a view has no
/// comparable pair.
pub fn gt_quality(gt1: &[f64], rec1: &[f64], gt2: &[f64], rec2: &[f64]) -> Option<GtQuality> {
    let a = ordinal_agreement(gt1, rec1);
    let b = ordinal_agreement(gt2, rec2);
    let (q1, q2) = (a.fraction()?, b.fraction()?);
    Some(GtQuality {
        q1,
        q2,
        mean: 0.5 * (q1 + q2),
        points1: gt1.iter().filter(|g| valid_gt(**g)).count(),
        points2: gt2.iter().filter(|g| valid_gt(**g)).count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The O(n²) definition.
    fn brute_force(gt: &[f64], rec: &[f64]) -> OrdinalAgreement {
        let idx: Vec<usize> = (0..gt.len()).filter(|&i| valid_gt(gt[i])).collect();
        let (mut agreeing, mut comparable) = (0, 0);
        for (a, &i) in idx.iter().enumerate() {
            for &j in &idx[a + 1..] {
                if gt[i] == gt[j] {
                    continue;
                }
                comparable += 1;
                let (near, far) = if gt[i] < gt[j] { (i, j) } else { (j, i) };
                if rec[near] < rec[far] {
                    agreeing += 1;
                }
            }
        }
        OrdinalAgreement { agreeing, comparable }
    }

    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn equals_the_quadratic_reference_exactly() {
        let mut s = 7u64;
        for trial in 0..200 {
            let n = 1 + (lcg(&mut s) * 120.0) as usize;
            // Quantised values make ties in both GT and reconstruction common.
            let levels = if trial % 2 == 0 { 8.0 } else { 1000.0 };
            let gt: Vec<f64> = (0..n)
                .map(|_| match (lcg(&mut s) * 10.0) as u32 {
                    0 => 0.0,
                    1 => f64::NAN,
                    _ => 0.5 + (lcg(&mut s) * levels).floor(),
                })
                .collect();
            let rec: Vec<f64> = (0..n)
                .map(|_| {
                    if lcg(&mut s) < 0.05 {
                        f64::NAN
                    } else {
                        (lcg(&mut s) * levels).floor() - 2.0
                    }
                })
                .collect();
            assert_eq!(ordinal_agreement(&gt, &rec), brute_force(&gt, &rec), "trial {trial}");
        }
    }

    #[test]
    fn perfect_depths_score_one_and_random_depths_one_half() {
        let mut s = 11u64;
        let gt: Vec<f64> = (0..2000).map(|_| 1.0 + 9.0 * lcg(&mut s)).collect();
        let scaled: Vec<f64> = gt.iter().map(|g| 0.37 * g).collect();
        let q = gt_quality(&gt, &scaled, &gt, &scaled).expect("quality");
        assert_eq!(q.mean, 1.0);
        let random: Vec<f64> = (0..2000).map(|_| lcg(&mut s)).collect();
        let q = gt_quality(&gt, &random, &gt, &random).expect("quality");
        assert!((q.mean - 0.5).abs() < 0.05, "{}", q.mean);
        let reversed: Vec<f64> = gt.iter().map(|g| -g).collect();
        assert_eq!(ordinal_agreement(&gt, &reversed).agreeing, 0);
        // A tie in the reconstruction disagrees.
        let flat = vec![1.0; 2000];
        assert_eq!(ordinal_agreement(&gt, &flat).agreeing, 0);
        assert!(gt_quality(&[1.0], &[1.0], &[1.0], &[1.0]).is_none());
    }
}
