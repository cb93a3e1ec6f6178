//! GT agreement of the point pairs a reconstruction can give the miner: the pairs whose
//! reconstructed depths have an order under the miner's rule ([`DepthOrderRule`]: the 2 %
//! margin and the triangulation-uncertainty test), judged against GT depth as the mining GT test
//! judges written pairs (pairs with invalid or equal GT depth do not count). A record's GT
//! quality counts every pair with distinct GT depth, nearly equal depths included, where a
//! sensor's depth noise decides the order; this is the figure to compare with the mining GT
//! test's agreement of written pairs.

use depthmine_dataset::ReconstructionRecord;
use depthmine_geometry::DepthOrderRule;
use depthmine_groundtruth::OrdinalAgreement;

/// A point of one view that can form relative-depth pairs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrderablePoint {
    /// Its index in the record's points.
    pub index: usize,
    /// Pixel column in that view.
    pub x: f64,
    /// Pixel row in that view.
    pub y: f64,
    /// Reconstructed depth (finite, > 0).
    pub depth: f64,
    /// Relative depth uncertainty σ_z / z ([`DepthOrderRule::relative_sigma`]).
    pub sigma: f64,
}

/// The points of view `view` (0: the record's first frame) the miner may pair, in the record's
/// order: a finite, positive reconstructed depth and a position inside the image. The one
/// definition behind the miner's relative-depth pairs and [`ordered_pair_agreement`].
pub fn orderable_points(record: &ReconstructionRecord, view: usize, rule: &DepthOrderRule) -> Vec<OrderablePoint> {
    let (w, h) = (f64::from(record.width), f64::from(record.height));
    record
        .points
        .iter()
        .enumerate()
        .filter_map(|(index, p)| {
            let (x, y, z) = if view == 0 {
                (p.x1, p.y1, p.depth1)
            } else {
                (p.x2, p.y2, p.depth2)
            };
            let depth = z.filter(|z| z.is_finite() && *z > 0.0)?;
            let sigma = rule.relative_sigma(record.focal_px, p.tri_angle_deg);
            (x >= -0.5 && y >= -0.5 && x < w - 0.5 && y < h - 0.5).then_some(OrderablePoint {
                index,
                x,
                y,
                depth,
                sigma,
            })
        })
        .collect()
}

/// Pairs of view `view` (0: the record's first frame) ordered by `rule` whose order the GT
/// depths `gt` (one per point of the record, 0 or non-finite = invalid) confirm, out of those
/// with valid, distinct GT depths. Every such pair is counted, not a sample.
pub fn ordered_pair_agreement(
    record: &ReconstructionRecord,
    view: usize,
    gt: &[f64],
    rule: &DepthOrderRule,
) -> OrdinalAgreement {
    // (the point, its GT depth) of the points the miner could pair that have valid GT.
    let points: Vec<(OrderablePoint, f64)> = orderable_points(record, view, rule)
        .into_iter()
        .filter_map(|p| {
            let g = *gt.get(p.index)?;
            (g.is_finite() && g > 0.0).then_some((p, g))
        })
        .collect();
    let (mut agreeing, mut comparable) = (0u64, 0u64);
    for (i, (a, ga)) in points.iter().enumerate() {
        for (b, gb) in &points[i + 1..] {
            if ga == gb || !rule.is_ordered(a.depth, a.sigma, b.depth, b.sigma) {
                continue;
            }
            comparable += 1;
            agreeing += u64::from((a.depth > b.depth) == (ga > gb));
        }
    }
    OrdinalAgreement { agreeing, comparable }
}

#[cfg(test)]
mod tests {
    use super::*;
    use depthmine_dataset::{PointRecord, TimingsRecord};

    fn record(depth: impl Fn(usize) -> f64, n: usize) -> ReconstructionRecord {
        ReconstructionRecord {
            sequence: "s".into(),
            frames: [0, 1],
            width: 100,
            height: 100,
            focal_px: 1000.0,
            focal_observable: true,
            mean_reproj_error_px: 0.1,
            num_matches: n,
            points: (0..n)
                .map(|i| PointRecord {
                    x1: i as f64,
                    y1: 5.0,
                    x2: i as f64,
                    y2: 6.0,
                    depth1: Some(depth(i)),
                    depth2: Some(depth(i)),
                    sampson_px: 0.1,
                    tri_angle_deg: 20.0,
                })
                .collect(),
            gt_quality: None,
            scenario: None,
            timings_ms: TimingsRecord::default(),
        }
    }

    #[test]
    fn pairs_under_the_margin_do_not_count_and_the_rest_are_judged_by_gt() {
        // Depths 1, 1.01, 1.02, …: neighbours are under the 2 % margin; the GT agrees except
        // that points 0 and 5 are swapped in it.
        let n = 20;
        let rec = record(|i| 1.0 + 0.01 * i as f64, n);
        let mut gt: Vec<f64> = (0..n).map(|i| 2.0 + i as f64).collect();
        gt.swap(0, 5);
        let rule = DepthOrderRule::default();
        let a = ordered_pair_agreement(&rec, 0, &gt, &rule);
        // Brute force with the margin alone (at f = 1000 px and 20° of parallax the uncertainty
        // test asks less than the margin).
        let (mut agree, mut total) = (0, 0);
        for i in 0..n {
            for j in i + 1..n {
                let (zi, zj) = (1.0 + 0.01 * i as f64, 1.0 + 0.01 * j as f64);
                if (zj / zi).ln() >= 1.02f64.ln() {
                    total += 1;
                    agree += u64::from((zi > zj) == (gt[i] > gt[j]));
                }
            }
        }
        assert_eq!((a.agreeing, a.comparable), (agree, total));
        assert!(total < (n * (n - 1) / 2) as u64, "the margin drops the nearest pairs");
        assert!(agree < total, "the swapped points disagree");
        // A flipped reconstruction disagrees on every pair of an unswapped GT.
        let flipped = record(|i| 2.0 - 0.01 * i as f64, n);
        let in_order: Vec<f64> = (0..n).map(|i| 2.0 + i as f64).collect();
        let f = ordered_pair_agreement(&flipped, 1, &in_order, &rule);
        assert!(f.comparable > 0);
        assert_eq!(f.agreeing, 0);
    }

    #[test]
    fn invalid_and_tied_gt_and_points_outside_the_image_are_skipped() {
        let rec = record(|i| 1.0 + 0.5 * i as f64, 4);
        let rule = DepthOrderRule::default();
        let a = ordered_pair_agreement(&rec, 0, &[1.0, 0.0, f64::NAN, 4.0], &rule);
        assert_eq!((a.agreeing, a.comparable), (1, 1));
        let tied = ordered_pair_agreement(&rec, 0, &[3.0, 3.0, 3.0, 3.0], &rule);
        assert_eq!(tied.comparable, 0);
        let mut outside = rec.clone();
        outside.points[3].x1 = 100.0;
        let o = ordered_pair_agreement(&outside, 0, &[1.0, 2.0, 3.0, 4.0], &rule);
        assert_eq!(o.comparable, 3);
        // Low parallax: the uncertainty test removes pairs the margin alone would keep.
        let mut blurry = rec.clone();
        for p in &mut blurry.points {
            p.tri_angle_deg = 0.05;
        }
        let b = ordered_pair_agreement(&blurry, 0, &[1.0, 2.0, 3.0, 4.0], &rule);
        assert!(b.comparable < 6);
    }
}
