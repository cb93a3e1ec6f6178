//! Cross-reconstruction consistency, a quality signal that needs no ground truth (issue #15,
//! beyond the paper): a frame is usually reconstructed with several partners, and the depth
//! orders those reconstructions give to the same keypoints of that frame should agree. A
//! reconstruction whose depth orders disagree with its frames' other reconstructions is likely
//! wrong (a flipped or degenerate solution), whatever its own cues say.
//!
//! Keypoints are identified by their exact pixel coordinates: every reconstruction of a frame
//! uses the same SIFT keypoints of it (the miner and `qanet build-set` extract a frame's
//! features once), so a keypoint shared by two reconstructions has bit-identical coordinates.

use std::collections::HashMap;

use depthmine_dataset::ReconstructionRecord;
use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// How reconstructions are compared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConsistencyOptions {
    /// A keypoint pair has a depth order in a reconstruction only when its depths differ by at
    /// least this ratio there (the miner's point-pair rule). Default 1.02.
    pub min_depth_ratio: f64,
    /// Keypoint pairs compared per two reconstructions of a frame, sampled when there are more
    /// (so large reconstructions do not cost quadratic time). Default 2000.
    pub max_pairs_per_comparison: usize,
    /// Fewest shared keypoints for two reconstructions to be compared. Default 8.
    pub min_shared_points: usize,
    /// Seed of the pair sampling. Default 0.
    pub seed: u64,
}

impl Default for ConsistencyOptions {
    fn default() -> Self {
        Self {
            min_depth_ratio: 1.02,
            max_pairs_per_comparison: 2000,
            min_shared_points: 8,
            seed: 0,
        }
    }
}

/// One reconstruction's agreement with the other reconstructions of its two frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Consistency {
    /// Share of compared keypoint pairs whose depth order agrees with the other
    /// reconstruction's, over all its comparisons (0–1).
    pub agreement: f64,
    /// Keypoint pairs compared (ordered in both reconstructions).
    pub compared_pairs: usize,
    /// Other reconstructions it was compared with.
    pub partners: usize,
}

/// The depths one reconstruction gives to the keypoints of one frame, by keypoint (the bits of
/// its x and y).
type ViewDepths = HashMap<(u64, u64), f64>;

/// The depths one reconstruction gives to the keypoints of one of its frames, by keypoint.
fn depths_of_view(record: &ReconstructionRecord, view: usize) -> ViewDepths {
    record
        .points
        .iter()
        .filter_map(|p| {
            let (x, y, d) = if view == 0 {
                (p.x1, p.y1, p.depth1)
            } else {
                (p.x2, p.y2, p.depth2)
            };
            let d = d.filter(|d| d.is_finite() && *d > 0.0)?;
            Some(((x.to_bits(), y.to_bits()), d))
        })
        .collect()
}

/// (agreeing, compared) keypoint pairs between two reconstructions' depths of one frame.
fn compare(
    a: &HashMap<(u64, u64), f64>,
    b: &HashMap<(u64, u64), f64>,
    options: &ConsistencyOptions,
    seed: u64,
) -> (usize, usize) {
    let mut shared: Vec<(&(u64, u64), f64, f64)> = a
        .iter()
        .filter_map(|(k, da)| b.get(k).map(|db| (k, *da, *db)))
        .collect();
    if shared.len() < options.min_shared_points.max(2) {
        return (0, 0);
    }
    // Hash-map order is arbitrary: sort by keypoint so sampling is reproducible.
    shared.sort_by_key(|s| *s.0);
    let n = shared.len();
    let all_pairs = n * (n - 1) / 2;
    let log_ratio = options.min_depth_ratio.max(1.0).ln();
    let mut agree_compared = (0, 0);
    let mut visit = |i: usize, j: usize| {
        let (la, lb) = ((shared[i].1 / shared[j].1).ln(), (shared[i].2 / shared[j].2).ln());
        if la.abs() >= log_ratio && lb.abs() >= log_ratio {
            agree_compared.1 += 1;
            if la.signum() == lb.signum() {
                agree_compared.0 += 1;
            }
        }
    };
    if all_pairs <= options.max_pairs_per_comparison {
        for i in 0..n {
            for j in i + 1..n {
                visit(i, j);
            }
        }
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for k in sample(&mut rng, all_pairs, options.max_pairs_per_comparison) {
            // The k-th pair (i < j) in row-major order of the upper triangle.
            let (mut i, mut rest) = (0, k);
            while rest >= n - 1 - i {
                rest -= n - 1 - i;
                i += 1;
            }
            visit(i, i + 1 + rest);
        }
    }
    agree_compared
}

/// Builds the consistency of a stream of reconstructions frame by frame, holding only the
/// keypoint depths of frames not yet finished (the miner finishes a frame when its last pair is
/// done, so memory follows its frame window, not the video's length).
#[derive(Debug)]
pub struct ConsistencyAccumulator {
    options: ConsistencyOptions,
    /// Per frame not finished yet: (reconstruction id, its depths of the frame's keypoints).
    open: HashMap<(String, u32), Vec<(usize, ViewDepths)>>,
    totals: Vec<(usize, usize, usize)>,
}

impl ConsistencyAccumulator {
    /// Empty.
    pub fn new(options: ConsistencyOptions) -> Self {
        Self {
            options,
            open: HashMap::new(),
            totals: Vec::new(),
        }
    }

    /// Adds a reconstruction; returns its id (0, 1, 2, … in the order added).
    pub fn add(&mut self, record: &ReconstructionRecord) -> usize {
        let id = self.totals.len();
        self.totals.push((0, 0, 0));
        for view in 0..2 {
            self.open
                .entry((record.sequence.clone(), record.frames[view]))
                .or_default()
                .push((id, depths_of_view(record, view)));
        }
        id
    }

    /// Compares the reconstructions of one frame with each other and forgets the frame (call it
    /// once no reconstruction of the frame is still to come).
    pub fn finish_frame(&mut self, sequence: &str, frame: u32) {
        let Some(views) = self.open.remove(&(sequence.to_owned(), frame)) else {
            return;
        };
        for a in 0..views.len() {
            for b in a + 1..views.len() {
                let (ia, ib) = (views[a].0, views[b].0);
                if ia == ib {
                    continue;
                }
                let seed = depthmine_dataset::seed::indexed(self.options.seed, ((ia as u64) << 32) | ib as u64);
                let (agree, compared) = compare(&views[a].1, &views[b].1, &self.options, seed);
                if compared == 0 {
                    continue;
                }
                for i in [ia, ib] {
                    self.totals[i].0 += agree;
                    self.totals[i].1 += compared;
                    self.totals[i].2 += 1;
                }
            }
        }
    }

    /// Finishes every open frame and returns the consistency of each reconstruction, by id
    /// (`None` for one with no comparable partner).
    pub fn finish(mut self) -> Vec<Option<Consistency>> {
        let mut keys: Vec<(String, u32)> = self.open.keys().cloned().collect();
        keys.sort_unstable();
        for (sequence, frame) in keys {
            self.finish_frame(&sequence, frame);
        }
        self.totals
            .into_iter()
            .map(|(agree, compared, partners)| {
                (compared > 0).then(|| Consistency {
                    agreement: agree as f64 / compared as f64,
                    compared_pairs: compared,
                    partners,
                })
            })
            .collect()
    }
}

/// The consistency of every record with the other records of its frames (same `sequence`, a
/// frame id in common); `None` for a record with no comparable partner.
pub fn cross_reconstruction_consistency(
    records: &[ReconstructionRecord],
    options: &ConsistencyOptions,
) -> Vec<Option<Consistency>> {
    let mut acc = ConsistencyAccumulator::new(*options);
    for r in records {
        acc.add(r);
    }
    acc.finish()
}

/// QANet's score fused with the cross-reconstruction agreement, per reconstruction: the mean of
/// the two normalised ranks (0 = lowest, 1 = highest, ties averaged), each rank taken among
/// the given reconstructions (the agreement's among those that have one). A reconstruction
/// without an agreement (no partner) keeps its score's rank in place of it. No weight is
/// fitted: the two signals fail differently (QANet on real footage, consistency on SUN3D;
/// docs/benchmarks.md), and their mean rank ranked better than either on most sets measured.
pub fn fused_rank_keys(scores: &[f64], agreements: &[Option<f64>]) -> Vec<f64> {
    assert_eq!(scores.len(), agreements.len(), "one agreement (or None) per score");
    let score_ranks = normalised_ranks(scores);
    let with: Vec<usize> = (0..scores.len()).filter(|&i| agreements[i].is_some()).collect();
    let agreement_ranks = normalised_ranks(&with.iter().filter_map(|&i| agreements[i]).collect::<Vec<_>>());
    let mut keys = score_ranks.clone();
    for (&i, r) in with.iter().zip(agreement_ranks) {
        keys[i] = 0.5 * (score_ranks[i] + r);
    }
    keys
}

/// Ranks scaled to 0–1 (ties averaged); a single value gets 0.5.
fn normalised_ranks(v: &[f64]) -> Vec<f64> {
    if v.len() < 2 {
        return vec![0.5; v.len()];
    }
    let n = v.len() as f64 - 1.0;
    mean_ranks(v).into_iter().map(|r| r / n).collect()
}

/// Spearman's rank correlation of two equally long series (ties get their mean rank); NaN
/// when either is constant or they have fewer than two values.
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "paired series");
    if a.len() < 2 {
        return f64::NAN;
    }
    let (ra, rb) = (mean_ranks(a), mean_ranks(b));
    let mean = (a.len() as f64 - 1.0) / 2.0;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        sab += (x - mean) * (y - mean);
        saa += (x - mean) * (x - mean);
        sbb += (y - mean) * (y - mean);
    }
    if saa == 0.0 || sbb == 0.0 {
        return f64::NAN;
    }
    sab / (saa * sbb).sqrt()
}

/// The 0-based rank of every value (ascending), ties given their mean rank.
pub fn mean_ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
    let mut r = vec![0.0; v.len()];
    let mut k = 0;
    while k < order.len() {
        let mut end = k;
        while end + 1 < order.len() && v[order[end + 1]] == v[order[k]] {
            end += 1;
        }
        let mean_rank = (k + end) as f64 / 2.0;
        for &i in &order[k..=end] {
            r[i] = mean_rank;
        }
        k = end + 1;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_records::point;

    #[test]
    fn fused_keys_average_the_two_ranks_and_fall_back_to_the_score() {
        // Scores rank c < a < b; agreements rank b < a (c has no partner).
        let keys = fused_rank_keys(&[2.0, 5.0, 1.0], &[Some(0.9), Some(0.4), None]);
        // a: score rank 0.5, agreement rank 1 → 0.75; b: 1 and 0 → 0.5; c: score rank 0 alone.
        assert_eq!(keys, vec![0.75, 0.5, 0.0]);
        // A high agreement lifts the lowest score above a higher one with the lowest agreement.
        let keys = fused_rank_keys(&[1.0, 2.0, 3.0], &[Some(0.99), Some(0.5), Some(0.6)]);
        assert_eq!(keys, vec![0.5, 0.25, 0.75]);
        assert_eq!(fused_rank_keys(&[4.0], &[Some(0.3)]), vec![0.5]);
        assert!(fused_rank_keys(&[], &[]).is_empty());
    }

    /// A record of frames `frames` whose frame-1 keypoints (k, k) have depth `depth(k)`.
    fn record(frames: [u32; 2], n: usize, depth: impl Fn(usize) -> f64) -> ReconstructionRecord {
        let points = (0..n)
            .map(|k| {
                let (x, d) = (k as f64, Some(depth(k)));
                point(x, x, x + 0.5, x, (d, d))
            })
            .collect();
        crate::test_records::record(frames, 100, 100, points)
    }

    #[test]
    fn agreeing_and_flipped_reconstructions_of_one_frame_are_told_apart() {
        let good = |k: usize| 1.0 + k as f64 * 0.1;
        let records = vec![
            record([0, 5], 40, good),
            record([0, 9], 40, |k| 3.0 * good(k)),  // same order, other scale
            record([0, 12], 40, |k| 1.0 / good(k)), // every order flipped
            record([20, 25], 40, good),             // shares no frame
        ];
        let c = cross_reconstruction_consistency(&records, &ConsistencyOptions::default());
        let (a, b, flipped) = (c[0].expect("a"), c[1].expect("b"), c[2].expect("flipped"));
        assert_eq!((a.partners, flipped.partners), (2, 2));
        // a agrees fully with b and not at all with the flipped one: one half.
        assert!((a.agreement - 0.5).abs() < 1e-12, "{a:?}");
        assert!((b.agreement - 0.5).abs() < 1e-12);
        assert_eq!(flipped.agreement, 0.0);
        assert!(c[3].is_none(), "no partner");
    }

    #[test]
    fn large_reconstructions_are_sampled_reproducibly() {
        // Depths 5 % apart: every keypoint pair has an order.
        let depth = |k: usize| (0.05 * k as f64).exp();
        let records = vec![record([0, 5], 300, depth), record([0, 9], 300, |k| 2.0 * depth(k))];
        let options = ConsistencyOptions::default();
        let c = cross_reconstruction_consistency(&records, &options);
        let first = c[0].expect("compared");
        assert_eq!(first.compared_pairs, options.max_pairs_per_comparison);
        assert_eq!(first.agreement, 1.0);
        assert_eq!(c, cross_reconstruction_consistency(&records, &options));
        // Finishing frames one by one as a stream gives the same.
        let mut acc = ConsistencyAccumulator::new(options);
        records.iter().for_each(|r| {
            acc.add(r);
        });
        for frame in [9, 0, 5] {
            acc.finish_frame("s", frame);
        }
        assert_eq!(acc.finish(), c);
    }

    #[test]
    fn spearman_handles_ties_and_order() {
        assert!((spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]) - 1.0).abs() < 1e-12);
        assert!((spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        let r = spearman(&[1.0, 1.0, 2.0, 3.0], &[1.0, 2.0, 3.0, 4.0]);
        assert!(r > 0.9 && r < 1.0, "{r}");
        assert!(spearman(&[1.0, 1.0], &[1.0, 2.0]).is_nan());
    }
}
