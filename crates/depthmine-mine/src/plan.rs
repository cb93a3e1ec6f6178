//! Frame pairs to reconstruct: within each shot, seeded, with a temporal gap in range and a
//! per-shot budget (docs/architecture.md §6).

use depthmine_video::Shot;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::options::PairOptions;

pub use depthmine_dataset::manifest::FramePair;

/// The pairs of all `shots`, sorted by (second, first): the order pass 2 can reconstruct them
/// in as frames arrive. Depends only on the shots, the options and `seed`.
pub fn plan_pairs(shots: &[Shot], options: &PairOptions, seed: u64) -> Vec<FramePair> {
    let mut pairs = Vec::new();
    for shot in shots {
        if shot.len() <= options.gap_min {
            continue;
        }
        let budget = shot
            .len()
            .div_ceil(options.frames_per_pair)
            .min(options.max_pairs_per_shot.unwrap_or(usize::MAX));
        let stride = options.frame_stride.max(1);
        // Gaps are multiples of the stride within [gap_min, min(gap_max, shot length − 1)].
        let (min_mult, max_mult) = (
            options.gap_min.div_ceil(stride),
            options.gap_max.min(shot.len() - 1) / stride,
        );
        if max_mult < min_mult {
            continue;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(depthmine_dataset::seed::shot_seed(seed, shot.start));
        let mut chosen: Vec<FramePair> = Vec::with_capacity(budget);
        let mut attempts = 0;
        while chosen.len() < budget && attempts < 20 * budget {
            attempts += 1;
            let gap = stride * rng.random_range(min_mult..=max_mult);
            let first = shot.start + stride * rng.random_range(0..=(shot.len() - 1 - gap) / stride);
            let pair = FramePair {
                first,
                second: first + gap,
            };
            if !chosen.contains(&pair) {
                chosen.push(pair);
            }
        }
        pairs.extend(chosen);
    }
    pairs.sort_by_key(|p| (p.second, p.first));
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_stay_in_their_shot_with_gaps_in_range() {
        let shots = [
            Shot { start: 0, end: 100 },
            Shot { start: 100, end: 103 },
            Shot { start: 103, end: 400 },
        ];
        let o = PairOptions::default();
        assert!(o.frame_stride > 1, "the default plan shares frames");
        let pairs = plan_pairs(&shots, &o, 7);
        assert!(!pairs.is_empty());
        for p in &pairs {
            let gap = p.second - p.first;
            assert!((o.gap_min..=o.gap_max).contains(&gap), "{p:?}");
            let shot = shots
                .iter()
                .find(|s| (s.start..s.end).contains(&p.first))
                .expect("in a shot");
            assert!(p.second < shot.end, "{p:?} crosses the cut at {}", shot.end);
        }
        // The 3-frame shot is shorter than the smallest gap; budgets grow with the shot:
        // ⌈100/3⌉ = 34, ⌈297/3⌉ = 99.
        assert_eq!(pairs.iter().filter(|p| p.first < 100).count(), 34);
        assert_eq!(pairs.iter().filter(|p| p.first >= 103).count(), 99);
        // A cap binds only on the long shot.
        let capped = PairOptions {
            max_pairs_per_shot: Some(40),
            ..o
        };
        let c = plan_pairs(&shots, &capped, 7);
        assert_eq!(c.iter().filter(|p| p.first < 100).count(), 34);
        assert_eq!(c.iter().filter(|p| p.first >= 103).count(), 40);
        assert!(pairs
            .windows(2)
            .all(|w| (w[0].second, w[0].first) < (w[1].second, w[1].first)));
        // Frames on the stride grid of their shot, so pairs share frames.
        for p in &pairs {
            let start = shots
                .iter()
                .find(|s| (s.start..s.end).contains(&p.first))
                .map_or(0, |s| s.start);
            assert_eq!((p.first - start) % o.frame_stride, 0, "{p:?}");
            assert_eq!((p.second - p.first) % o.frame_stride, 0, "{p:?}");
        }
        let frames: std::collections::BTreeSet<usize> = pairs.iter().flat_map(|p| [p.first, p.second]).collect();
        assert!(
            frames.len() < 2 * pairs.len() * 3 / 4,
            "{} frames for {} pairs",
            frames.len(),
            pairs.len()
        );
        assert_eq!(plan_pairs(&shots, &o, 7), pairs, "deterministic per seed");
        assert_ne!(plan_pairs(&shots, &o, 8), pairs, "the seed matters");
    }

    #[test]
    fn a_long_shot_gives_as_many_pairs_per_frame_as_a_short_one_across_its_length() {
        let o = PairOptions::default();
        let short = plan_pairs(&[Shot { start: 0, end: 300 }], &o, 3);
        let long = plan_pairs(&[Shot { start: 0, end: 3000 }], &o, 3);
        assert_eq!((short.len(), long.len()), (100, 1000));
        // Spread over the whole shot, not its start: every tenth of it has its share.
        for k in 0..10 {
            let n = long.iter().filter(|p| p.first / 300 == k).count();
            assert!((60..=140).contains(&n), "tenth {k}: {n} pairs");
        }
    }
}
