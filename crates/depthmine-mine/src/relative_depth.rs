//! Relative-depth point pairs of one frame from a reconstruction (docs/architecture.md §6): up to K pairs
//! among its reconstructed points, skipping pairs whose depth ratio is under the margin.

use std::collections::HashSet;

use depthmine_dataset::ReconstructionRecord;
use depthmine_pipeline::orderable_points;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::options::RelativeDepthOptions;

/// One annotation column: pixel coordinates of A and B and r = +1 when A is farther than B
/// (z_A > z_B), −1 when closer (the YouTube3D/DIW convention).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RelativePair {
    /// Point A, pixels.
    pub x_a: f64,
    /// Point A, pixels.
    pub y_a: f64,
    /// Point B, pixels.
    pub x_b: f64,
    /// Point B, pixels.
    pub y_b: f64,
    /// +1 when A is farther than B, −1 when closer.
    pub relation: i8,
}

impl RelativePair {
    /// (y_A, x_A, y_B, x_B, r) with coordinates normalised to [0, 1] by height and width:
    /// v = (pixel + 0.5) / size, so ⌊v·size⌋ is the pixel again.
    pub fn normalized(&self, width: u32, height: u32) -> [f32; 5] {
        let (w, h) = (f64::from(width), f64::from(height));
        let n = |v: f64, s: f64| (((v + 0.5) / s).clamp(0.0, 1.0)) as f32;
        [
            n(self.y_a, h),
            n(self.x_a, w),
            n(self.y_b, h),
            n(self.x_b, w),
            f32::from(self.relation),
        ]
    }
}

/// Pairs for view `view` (0 = the record's first frame, 1 = its second). Deterministic per `seed`.
pub fn sample_relative_pairs(
    record: &ReconstructionRecord,
    view: usize,
    options: &RelativeDepthOptions,
    seed: u64,
) -> Vec<RelativePair> {
    let rule = options.order_rule();
    let points = orderable_points(record, view, &rule);
    let n = points.len();
    let k = options.max_pairs_per_image;
    if n < 2 || k == 0 {
        return Vec::new();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut seen = HashSet::new();
    let mut out = Vec::with_capacity(k.min(n * (n - 1) / 2));
    let mut attempts = 0;
    while out.len() < k && attempts < 30 * k {
        attempts += 1;
        let a = rng.random_range(0..n);
        let b = rng.random_range(0..n);
        if a == b || !seen.insert((a.min(b), a.max(b))) {
            continue;
        }
        let (pa, pb) = (points[a], points[b]);
        if !rule.is_ordered(pa.depth, pa.sigma, pb.depth, pb.sigma) {
            continue;
        }
        out.push(RelativePair {
            x_a: pa.x,
            y_a: pa.y,
            x_b: pb.x,
            y_b: pb.y,
            relation: if pa.depth > pb.depth { 1 } else { -1 },
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use depthmine_dataset::{PointRecord, TimingsRecord};

    fn record(depths: &[f64]) -> ReconstructionRecord {
        ReconstructionRecord {
            sequence: "s".into(),
            frames: [0, 1],
            width: 100,
            height: 50,
            focal_px: 80.0,
            focal_observable: true,
            mean_reproj_error_px: 0.1,
            num_matches: depths.len(),
            points: depths
                .iter()
                .enumerate()
                .map(|(i, &d)| PointRecord {
                    x1: i as f64,
                    y1: (i % 50) as f64,
                    x2: 99.0 - i as f64,
                    y2: 10.0,
                    depth1: Some(d),
                    depth2: Some(2.0 * d),
                    sampson_px: 0.1,
                    tri_angle_deg: 2.0,
                })
                .collect(),
            gt_quality: None,
            scenario: None,
            timings_ms: TimingsRecord::default(),
        }
    }

    #[test]
    fn relations_follow_depth_and_respect_the_margin() {
        let depths: Vec<f64> = (0..60).map(|i| 1.0 + 0.01 * i as f64).collect();
        let rec = record(&depths);
        let o = RelativeDepthOptions {
            uncertainty_sigmas: 0.0,
            ..Default::default()
        };
        for view in [0, 1] {
            let pairs = sample_relative_pairs(&rec, view, &o, 3);
            assert!(pairs.len() > 100);
            for p in &pairs {
                let z = |x: f64| {
                    let i = if view == 0 { x } else { 99.0 - x } as usize;
                    depths[i]
                };
                let (za, zb) = (z(p.x_a), z(p.x_b));
                assert!(za.max(zb) / za.min(zb) >= o.min_depth_ratio);
                assert_eq!(p.relation, if za > zb { 1 } else { -1 });
            }
            assert_eq!(sample_relative_pairs(&rec, view, &o, 3), pairs);
        }
    }

    #[test]
    fn caps_and_degenerate_inputs() {
        let rec = record(&(0..200).map(|i| 1.0 + i as f64).collect::<Vec<_>>());
        assert_eq!(
            sample_relative_pairs(&rec, 0, &RelativeDepthOptions::default(), 1).len(),
            300
        );
        // All points at one depth: no pair clears the margin.
        assert!(sample_relative_pairs(&record(&[2.0; 40]), 0, &RelativeDepthOptions::default(), 1).is_empty());
        assert!(sample_relative_pairs(&record(&[2.0]), 0, &RelativeDepthOptions::default(), 1).is_empty());
    }

    #[test]
    fn low_parallax_points_need_clearly_different_depths() {
        // σ_z/z = 0.5 / (80 · 2°) ≈ 0.18 per point: a pair needs ln(ratio) ≥ 2·0.25 ≈ 0.51.
        let depths: Vec<f64> = (0..20).map(|i| 1.0 + 0.05 * i as f64).collect();
        let rec = record(&depths);
        let pairs = sample_relative_pairs(&rec, 0, &RelativeDepthOptions::default(), 3);
        assert!(!pairs.is_empty());
        for p in &pairs {
            let (za, zb) = (depths[p.x_a as usize], depths[p.x_b as usize]);
            let u = 0.5 / (80.0 * 2f64.to_radians());
            assert!((za.max(zb) / za.min(zb)).ln() >= 2.0 * u.hypot(u) - 1e-9);
        }
        let loose = RelativeDepthOptions {
            uncertainty_sigmas: 0.0,
            ..Default::default()
        };
        assert!(sample_relative_pairs(&rec, 0, &loose, 3).len() > pairs.len());
    }

    #[test]
    fn normalised_coordinates_invert_to_the_pixel() {
        let p = RelativePair {
            x_a: 0.0,
            y_a: 49.0,
            x_b: 99.0,
            y_b: 0.0,
            relation: -1,
        };
        let v = p.normalized(100, 50);
        assert_eq!(((v[0] * 50.0).floor(), (v[1] * 100.0).floor()), (49.0, 0.0));
        assert_eq!(((v[2] * 50.0).floor(), (v[3] * 100.0).floor()), (0.0, 99.0));
        assert!(v[..4].iter().all(|c| (0.0..=1.0).contains(c)));
        assert_eq!(v[4], -1.0);
    }
}
