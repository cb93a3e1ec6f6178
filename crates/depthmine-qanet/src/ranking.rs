//! Quality-ranking curves and their summary numbers.

use serde::Serialize;

/// Mean GT quality of the top n % of `quality` ranked by `score` (descending), n = 1..=100.
/// Ties in score keep the input order, so the curve is deterministic.
pub fn ranking_curve(score: &[f64], quality: &[f64]) -> Vec<f64> {
    assert_eq!(score.len(), quality.len(), "one score per reconstruction");
    let n = quality.len();
    if n == 0 {
        return vec![f64::NAN; 100];
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| score[b].total_cmp(&score[a]).then(a.cmp(&b)));
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0);
    for &i in &order {
        prefix.push(prefix.last().copied().unwrap_or(0.0) + quality[i]);
    }
    (1..=100)
        .map(|pct| {
            let k = ((pct as f64 / 100.0 * n as f64).round() as usize).clamp(1, n);
            prefix[k] / k as f64
        })
        .collect()
}

/// Area under a curve of 100 points, in % (the curve's mean × 100).
pub fn auc_percent(curve: &[f64]) -> f64 {
    100.0 * curve.iter().sum::<f64>() / curve.len().max(1) as f64
}

/// A ranking's numbers beside the upper bound and random.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RankingReport {
    /// AUC of the quality-ranking curve, %.
    pub auc: f64,
    /// AUC of the upper bound (ranked by GT quality), %.
    pub auc_upper: f64,
    /// AUC of a random ranking (the mean quality), %.
    pub auc_random: f64,
    /// (auc − random) / (upper − random).
    pub gap_share: f64,
    /// Mean GT quality of the top 10 % and 20 %.
    pub top10: f64,
    /// See `top10`.
    pub top20: f64,
    /// The curve: mean GT quality of the top n %, n = 1..=100.
    pub curve: Vec<f64>,
    /// The upper bound's curve.
    pub curve_upper: Vec<f64>,
}

/// Evaluates `score` as a ranking of reconstructions with GT `quality`.
pub fn evaluate_ranking(score: &[f64], quality: &[f64]) -> RankingReport {
    let curve = ranking_curve(score, quality);
    let curve_upper = ranking_curve(quality, quality);
    let auc = auc_percent(&curve);
    let auc_upper = auc_percent(&curve_upper);
    let auc_random = 100.0 * quality.iter().sum::<f64>() / quality.len().max(1) as f64;
    let gap = auc_upper - auc_random;
    // Equal qualities leave no gap, though summing them in two orders can make one up (~1e-13).
    let flat = quality.iter().all(|&q| q == quality[0]);
    RankingReport {
        auc,
        auc_upper,
        auc_random,
        gap_share: if gap > 0.0 && !flat {
            (auc - auc_random) / gap
        } else {
            f64::NAN
        },
        top10: curve[9],
        top20: curve[19],
        curve,
        curve_upper,
    }
}

/// The filter threshold a miner should use: the lowest score τ such that the reconstructions
/// scoring ≥ τ have a mean GT quality of at least `target` (high precision, as much recall as
/// that allows).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ThresholdChoice {
    /// τ: the lowest score kept.
    pub threshold: f64,
    /// Share of the reconstructions kept at τ.
    pub kept_fraction: f64,
    /// Mean GT quality of the kept ones.
    pub mean_quality: f64,
}

/// `None` when not even the best-scored reconstruction reaches `target`.
pub fn choose_threshold(score: &[f64], quality: &[f64], target: f64) -> Option<ThresholdChoice> {
    assert_eq!(score.len(), quality.len(), "one score per reconstruction");
    let mut order: Vec<usize> = (0..score.len()).collect();
    order.sort_by(|&a, &b| score[b].total_cmp(&score[a]).then(a.cmp(&b)));
    let mut sum = 0.0;
    let mut best = None;
    for (k, &i) in order.iter().enumerate() {
        sum += quality[i];
        // Only cut between distinct scores: a threshold keeps all of a tie or none.
        let next_differs = order.get(k + 1).is_none_or(|&j| score[j] < score[i]);
        let mean = sum / (k + 1) as f64;
        if next_differs && mean >= target {
            best = Some(ThresholdChoice {
                threshold: score[i],
                kept_fraction: (k + 1) as f64 / score.len() as f64,
                mean_quality: mean,
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threshold_is_the_lowest_score_keeping_the_target_quality() {
        let score = [5.0, 4.0, 3.0, 2.0, 1.0];
        let quality = [1.0, 0.9, 0.8, 0.95, 0.1];
        // Means of the top k: 1.0, 0.95, 0.9, 0.9125, 0.75.
        let c = choose_threshold(&score, &quality, 0.9).expect("reachable");
        assert_eq!(c.threshold, 2.0);
        assert!((c.kept_fraction - 0.8).abs() < 1e-12);
        assert_eq!(
            choose_threshold(&score, &quality, 0.999).map(|c| c.threshold),
            Some(5.0)
        );
        assert!(choose_threshold(&score, &quality, 1.01).is_none());
        // Ties are kept or dropped together.
        let c = choose_threshold(&[1.0, 1.0], &[1.0, 0.5], 0.9);
        assert!(c.is_none());
    }

    #[test]
    fn perfect_ranking_is_the_upper_bound_and_constant_is_random() {
        let quality = [0.9, 0.1, 0.5, 0.7, 0.3];
        let r = evaluate_ranking(&quality, &quality);
        assert_eq!(r.auc, r.auc_upper);
        assert!((r.gap_share - 1.0).abs() < 1e-12);
        assert_eq!(r.curve[0], 0.9, "the top 1 % of 5 is the best one");
        assert!((r.curve[99] - 0.5).abs() < 1e-12, "100 % is the overall mean");
        // The reversed ranking is below random.
        let reversed: Vec<f64> = quality.iter().map(|q| -q).collect();
        assert!(evaluate_ranking(&reversed, &quality).gap_share < 0.0);
        // A curve is non-increasing for the perfect ranking.
        assert!(r.curve_upper.windows(2).all(|w| w[0] >= w[1] - 1e-12));
        // Equal qualities have no gap to share, whatever rounding makes of the two AUCs.
        assert!(evaluate_ranking(&[1.0, 2.0, 3.0], &[0.7, 0.7, 0.7]).gap_share.is_nan());
    }

    #[test]
    fn hand_computed_curve() {
        // Scores rank qualities as 1.0, 0.0, 0.5, 0.5 (n = 4).
        let curve = ranking_curve(&[4.0, 3.0, 2.0, 1.0], &[1.0, 0.0, 0.5, 0.5]);
        assert_eq!(curve[24], 1.0); // top 25 % = 1 item
        assert_eq!(curve[49], 0.5); // top 50 % = 2 items: (1 + 0)/2
        assert!((curve[74] - 0.5).abs() < 1e-12); // 3 items
        assert_eq!(curve[99], 0.5);
    }
}
