//! Score → expected GT quality, by isotonic regression (pool-adjacent-violators): the
//! non-decreasing step function of the score closest to the qualities in least squares. Fitted
//! on one labelled set and applied to another, it says what a score means on that footage, and
//! a τ can be read off it by a target precision instead of by hand.

use serde::{Deserialize, Serialize};

/// A fitted calibration: breakpoints of a non-decreasing step function.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IsotonicCalibration {
    /// Lowest score of each block, ascending.
    pub score_from: Vec<f64>,
    /// The block's fitted quality (non-decreasing).
    pub quality: Vec<f64>,
}

impl IsotonicCalibration {
    /// Fits `quality` as a non-decreasing function of `score`; `None` without data or with a
    /// non-finite value.
    pub fn fit(score: &[f64], quality: &[f64]) -> Option<Self> {
        assert_eq!(score.len(), quality.len(), "one quality per score");
        if score.is_empty() || score.iter().chain(quality).any(|v| !v.is_finite()) {
            return None;
        }
        let mut order: Vec<usize> = (0..score.len()).collect();
        order.sort_by(|&a, &b| score[a].total_cmp(&score[b]).then(a.cmp(&b)));
        // Blocks of (first score, last score, sum of qualities, count), merged while they
        // violate the order.
        let mut blocks: Vec<(f64, f64, f64, usize)> = Vec::new();
        for &i in &order {
            blocks.push((score[i], score[i], quality[i], 1));
            while blocks.len() >= 2 {
                let (b, a) = (blocks[blocks.len() - 1], blocks[blocks.len() - 2]);
                // Equal scores must share one value, and a lower mean after a higher one violates.
                if b.0 == a.1 || b.2 / b.3 as f64 <= a.2 / a.3 as f64 {
                    blocks.pop();
                    let last = blocks.len() - 1;
                    blocks[last] = (a.0, b.1, a.2 + b.2, a.3 + b.3);
                } else {
                    break;
                }
            }
        }
        Some(Self {
            score_from: blocks.iter().map(|b| b.0).collect(),
            quality: blocks.iter().map(|b| b.2 / b.3 as f64).collect(),
        })
    }

    /// The expected quality of a score: its block's value (the lowest block below the range).
    pub fn predict(&self, score: f64) -> f64 {
        let k = self.score_from.partition_point(|&s| s <= score);
        self.quality[k.saturating_sub(1)]
    }

    /// The lowest score whose expected quality reaches `target` (`None` when none does).
    pub fn threshold_for(&self, target: f64) -> Option<f64> {
        self.quality
            .iter()
            .position(|&q| q >= target)
            .map(|k| self.score_from[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pools_violators_into_a_non_decreasing_fit() {
        let c = IsotonicCalibration::fit(&[1.0, 2.0, 3.0, 4.0], &[0.2, 0.6, 0.4, 0.9]).expect("fit");
        // 0.6 and 0.4 pool into 0.5.
        assert_eq!(c.quality, vec![0.2, 0.5, 0.9]);
        assert_eq!(c.score_from, vec![1.0, 2.0, 4.0]);
        assert_eq!(
            (c.predict(0.0), c.predict(2.5), c.predict(3.99), c.predict(9.0)),
            (0.2, 0.5, 0.5, 0.9)
        );
        assert_eq!(c.threshold_for(0.5), Some(2.0));
        assert_eq!(c.threshold_for(0.95), None);
        assert!(c.quality.windows(2).all(|w| w[0] <= w[1]));
    }

    #[test]
    fn equal_scores_share_one_value_and_bad_input_is_none() {
        let c = IsotonicCalibration::fit(&[1.0, 1.0, 2.0], &[0.0, 1.0, 0.8]).expect("fit");
        assert_eq!(c.quality, vec![0.5, 0.8]);
        // A score equal to the last of a pooled block joins it, even when in order.
        let c = IsotonicCalibration::fit(&[1.0, 2.0, 2.0, 3.0], &[0.6, 0.2, 0.9, 1.0]).expect("fit");
        assert_eq!(c.score_from, vec![1.0, 3.0]);
        assert!(IsotonicCalibration::fit(&[], &[]).is_none());
        assert!(IsotonicCalibration::fit(&[f64::NAN], &[0.5]).is_none());
    }
}
