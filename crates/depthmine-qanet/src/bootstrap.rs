//! How far a ranking's gap share can be trusted on a small set: the set's reconstructions
//! resampled with replacement (a percentile bootstrap), each resample ranked by every ranking
//! under test. On the real RGB-D sets here (10–30 reconstructions each) the interval is wide,
//! and a difference between two rankings is only read as one when it holds in most resamples.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::ranking::evaluate_ranking;

/// Options of [`bootstrap_gap_shares`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BootstrapOptions {
    /// Resamples. Default 1000.
    pub resamples: usize,
    /// Central coverage of the interval. Default 0.95.
    pub level: f64,
    /// Seed of the resampling. Default 0.
    pub seed: u64,
}

impl Default for BootstrapOptions {
    fn default() -> Self {
        Self {
            resamples: 1000,
            level: 0.95,
            seed: 0,
        }
    }
}

/// One ranking's gap share under resampling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GapShareInterval {
    /// Lower end of the percentile interval.
    pub low: f64,
    /// Median over the resamples.
    pub median: f64,
    /// Upper end.
    pub high: f64,
    /// Share of the resamples in which this ranking's gap share is above every other
    /// ranking's (ties count for none).
    pub best_share: f64,
}

/// The bootstrap of every ranking in `scores` (each one score per reconstruction) over the
/// reconstructions with GT `quality`. Resamples whose qualities are all equal (no gap) are
/// skipped; `None` when no resample had a gap (or the set is empty).
pub fn bootstrap_gap_shares(
    scores: &[Vec<f64>],
    quality: &[f64],
    options: &BootstrapOptions,
) -> Option<Vec<GapShareInterval>> {
    let n = quality.len();
    if n == 0 || scores.is_empty() {
        return None;
    }
    assert!(scores.iter().all(|s| s.len() == n), "one score per reconstruction");
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut shares: Vec<Vec<f64>> = vec![Vec::with_capacity(options.resamples); scores.len()];
    let mut best = vec![0usize; scores.len()];
    let mut used = 0usize;
    let mut pick = vec![0usize; n];
    for _ in 0..options.resamples {
        for p in pick.iter_mut() {
            *p = rng.random_range(0..n);
        }
        let q: Vec<f64> = pick.iter().map(|&i| quality[i]).collect();
        let resampled: Vec<f64> = scores
            .iter()
            .map(|s| evaluate_ranking(&pick.iter().map(|&i| s[i]).collect::<Vec<_>>(), &q).gap_share)
            .collect();
        if resampled.iter().any(|g| g.is_nan()) {
            continue; // all qualities equal: no gap to share
        }
        used += 1;
        for (k, &g) in resampled.iter().enumerate() {
            shares[k].push(g);
            if resampled.iter().enumerate().all(|(j, &o)| j == k || g > o) {
                best[k] += 1;
            }
        }
    }
    if used == 0 {
        return None;
    }
    let tail = (1.0 - options.level.clamp(0.0, 1.0)) / 2.0;
    Some(
        shares
            .iter_mut()
            .zip(best)
            .map(|(v, wins)| {
                v.sort_by(f64::total_cmp);
                let at = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
                GapShareInterval {
                    low: at(tail),
                    median: at(0.5),
                    high: at(1.0 - tail),
                    best_share: wins as f64 / used as f64,
                }
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The quality plus a deterministic jitter larger than its steps.
    fn noisy_again(quality: &[f64]) -> Vec<f64> {
        quality
            .iter()
            .enumerate()
            .map(|(i, q)| q + 0.1 * ((i * 7919) % 13) as f64 / 13.0)
            .collect()
    }

    #[test]
    fn a_perfect_ranking_stays_perfect_and_noise_is_wide() {
        let quality: Vec<f64> = (0..30).map(|i| 0.5 + 0.015 * i as f64).collect();
        let perfect = quality.clone();
        let reversed: Vec<f64> = quality.iter().map(|q| -q).collect();
        let noisy = noisy_again(&quality);
        let options = BootstrapOptions::default();
        let r = bootstrap_gap_shares(&[perfect, reversed, noisy], &quality, &options).expect("intervals");
        assert!(
            (r[0].low - 1.0).abs() < 1e-12 && (r[0].high - 1.0).abs() < 1e-12,
            "{:?}",
            r[0]
        );
        assert!(r[1].high < -0.5, "a reversed ranking is far below random: {:?}", r[1]);
        assert!(
            r[2].low < r[2].median && r[2].median < r[2].high && r[2].high < 1.0,
            "{:?}",
            r[2]
        );
        // The perfect ranking wins every resample where the noisy one is not perfect too.
        assert!(r[0].best_share > 0.9 && r[2].best_share < 0.1, "{r:?}");
        let again = bootstrap_gap_shares(&[quality.clone(), noisy_again(&quality)], &quality, &options).expect("again");
        assert_eq!(again[1].low, r[2].low, "deterministic for a seed");
        let other = BootstrapOptions { seed: 1, ..options };
        let moved = bootstrap_gap_shares(&[quality.clone(), noisy_again(&quality)], &quality, &other).expect("other");
        assert_ne!(
            (moved[1].low, moved[1].high),
            (r[2].low, r[2].high),
            "another seed, other resamples"
        );
    }

    #[test]
    fn no_gap_no_interval() {
        assert!(bootstrap_gap_shares(&[vec![1.0, 2.0, 3.0]], &[0.7, 0.7, 0.7], &BootstrapOptions::default()).is_none());
        assert!(bootstrap_gap_shares(&[], &[0.7], &BootstrapOptions::default()).is_none());
    }
}
