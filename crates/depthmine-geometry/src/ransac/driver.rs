//! The LO-RANSAC driver.

use serde::{Deserialize, Serialize};

use super::{Estimator, UniformSampler};

/// Options of the LO-RANSAC loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RansacOptions {
    /// Inlier threshold on the residual (same units as `Estimator::residual_sq`'s square root). Default 1.0.
    pub threshold: f64,
    /// Probability of drawing at least one all-inlier sample before stopping. Default 0.9999.
    pub confidence: f64,
    /// Minimum number of trials, whatever the inlier ratio. Default 16.
    pub min_trials: usize,
    /// Maximum number of trials. Default 10 000.
    pub max_trials: usize,
    /// Maximum number of least-squares refits in one local optimisation. Default 4.
    pub local_optimization_iterations: usize,
    /// Most inliers one local-optimisation refit uses (an evenly spaced subset; as in LO-RANSAC,
    /// a few dozen points give the inlier set, the final refit gives the accuracy). Default 64.
    pub local_optimization_max_points: usize,
    /// Seed of the sampler. Default 0.
    pub seed: u64,
}

impl Default for RansacOptions {
    fn default() -> Self {
        Self {
            threshold: 1.0,
            confidence: 0.9999,
            min_trials: 16,
            max_trials: 10_000,
            local_optimization_iterations: 4,
            local_optimization_max_points: 64,
            seed: 0,
        }
    }
}

/// What the loop found.
#[derive(Debug, Clone)]
pub struct RansacResult<M> {
    /// The best model, refined by local optimisation.
    pub model: M,
    /// Indices of the data points within the threshold, ascending.
    pub inliers: Vec<usize>,
    /// Number of minimal samples drawn.
    pub num_trials: usize,
}

/// Why RANSAC returned no model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RansacError {
    /// Fewer data points than the minimal sample.
    #[error("{found} data points, at least {required} needed")]
    TooFewData {
        /// How many there are.
        found: usize,
        /// How many are needed.
        required: usize,
    },
    /// Options that cannot work.
    #[error("invalid RANSAC options: {0}")]
    InvalidOptions(&'static str),
    /// No trial gave a model.
    #[error("no model was found in {trials} trials")]
    NoModel {
        /// RANSAC trials run.
        trials: usize,
    },
}

impl RansacOptions {
    /// Checks the options.
    pub fn validate(&self) -> Result<(), RansacError> {
        if !(self.threshold.is_finite() && self.threshold > 0.0) {
            return Err(RansacError::InvalidOptions("threshold must be positive and finite"));
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(RansacError::InvalidOptions("confidence must be in (0, 1)"));
        }
        if self.max_trials == 0 || self.min_trials > self.max_trials {
            return Err(RansacError::InvalidOptions("need 0 < min_trials ≤ max_trials"));
        }
        Ok(())
    }
}

/// Trials needed to reach `confidence` given the inlier ratio and the sample size.
fn required_trials(inlier_ratio: f64, sample_size: usize, confidence: f64, max_trials: usize) -> usize {
    let p_good = inlier_ratio.powi(sample_size as i32);
    if p_good >= 1.0 - f64::EPSILON {
        return 1;
    }
    if p_good <= f64::MIN_POSITIVE {
        return max_trials;
    }
    let n = (1.0 - confidence).ln() / (1.0 - p_good).ln();
    if n.is_finite() {
        (n.ceil() as usize).min(max_trials)
    } else {
        max_trials
    }
}

/// Size of the pre-test probe set.
const PROBE_SIZE: usize = 32;
/// Keeps the probe set independent of the sample sequence.
const PROBE_SEED_SALT: u64 = 0x9e37_79b9_7f4a_7c15;

struct Scored<M> {
    model: M,
    score: f64,
    num_inliers: usize,
}

fn score_model<E: Estimator>(est: &E, model: &E::Model, threshold_sq: f64, bail_above: f64) -> Option<(f64, usize)> {
    est.score(model, threshold_sq, bail_above)
}

fn inlier_indices<E: Estimator>(est: &E, model: &E::Model, threshold_sq: f64) -> Vec<usize> {
    (0..est.num_data())
        .filter(|&i| est.residual_sq(model, i) < threshold_sq)
        .collect()
}

/// Local optimisation: refit on the inliers until the score stops improving.
fn local_optimize<E: Estimator>(
    est: &E,
    start: Scored<E::Model>,
    threshold_sq: f64,
    options: &RansacOptions,
) -> Scored<E::Model> {
    let mut best = start;
    for _ in 0..options.local_optimization_iterations {
        let inliers = inlier_indices(est, &best.model, threshold_sq);
        if inliers.len() <= est.min_sample_size() {
            break;
        }
        let cap = options.local_optimization_max_points.max(est.min_sample_size() + 1);
        let subset: Vec<usize> = if inliers.len() > cap {
            (0..cap).map(|k| inliers[k * inliers.len() / cap]).collect()
        } else {
            inliers
        };
        let Some(model) = est.fit_nonminimal(&subset) else {
            break;
        };
        match score_model(est, &model, threshold_sq, best.score) {
            Some((score, num_inliers)) if score < best.score => {
                best = Scored {
                    model,
                    score,
                    num_inliers,
                };
            }
            _ => break,
        }
    }
    best
}

/// Runs LO-RANSAC on `estimator`.
pub fn run_lo_ransac<E: Estimator>(
    estimator: &E,
    options: &RansacOptions,
) -> Result<RansacResult<E::Model>, RansacError> {
    options.validate()?;
    let n = estimator.num_data();
    let m = estimator.min_sample_size();
    if n < m {
        return Err(RansacError::TooFewData { found: n, required: m });
    }
    let threshold_sq = options.threshold * options.threshold;
    let mut sampler = UniformSampler::new(n, options.seed);
    let mut sample = vec![0usize; m];
    let mut candidates = Vec::with_capacity(4);
    let mut best: Option<Scored<E::Model>> = None;
    // Pre-test (in the spirit of Chum & Matas' T(d,d) and SPRT): a model must explain at least
    // half the share of a fixed random probe set that the best model explains before it is
    // scored on all data. A model from an all-inlier sample passes with overwhelming probability.
    let mut probe = vec![0usize; PROBE_SIZE.min(n)];
    UniformSampler::new(n, options.seed ^ PROBE_SEED_SALT).sample(&mut probe);
    let mut needed = options.max_trials;
    let mut trials = 0;
    while trials < needed.max(options.min_trials) && trials < options.max_trials {
        trials += 1;
        sampler.sample(&mut sample);
        candidates.clear();
        estimator.fit_minimal(&sample, &mut candidates);
        for model in candidates.drain(..) {
            if let Some(b) = &best {
                let required = (0.5 * b.num_inliers as f64 / n as f64 * probe.len() as f64).floor() as usize;
                let passed = probe
                    .iter()
                    .filter(|&&i| estimator.residual_sq(&model, i) < threshold_sq)
                    .count();
                if passed < required {
                    continue;
                }
            }
            let bail = best.as_ref().map_or(f64::INFINITY, |b| b.score);
            let Some((score, num_inliers)) = score_model(estimator, &model, threshold_sq, bail) else {
                continue;
            };
            if score >= bail || num_inliers < m {
                continue;
            }
            let improved = local_optimize(
                estimator,
                Scored {
                    model,
                    score,
                    num_inliers,
                },
                threshold_sq,
                options,
            );
            needed = required_trials(
                improved.num_inliers as f64 / n as f64,
                m,
                options.confidence,
                options.max_trials,
            );
            best = Some(improved);
        }
    }
    let best = best.ok_or(RansacError::NoModel { trials })?;
    let inliers = inlier_indices(estimator, &best.model, threshold_sq);
    Ok(RansacResult {
        model: best.model,
        inliers,
        num_trials: trials,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A 2-D line y = a·x + b, to test the driver apart from any geometry.
    struct LineEstimator {
        points: Vec<(f64, f64)>,
    }

    impl Estimator for LineEstimator {
        type Model = (f64, f64);
        fn num_data(&self) -> usize {
            self.points.len()
        }
        fn min_sample_size(&self) -> usize {
            2
        }
        fn fit_minimal(&self, s: &[usize], out: &mut Vec<(f64, f64)>) {
            let (p, q) = (self.points[s[0]], self.points[s[1]]);
            if (q.0 - p.0).abs() > 1e-9 {
                let a = (q.1 - p.1) / (q.0 - p.0);
                out.push((a, p.1 - a * p.0));
            }
        }
        fn fit_nonminimal(&self, idx: &[usize]) -> Option<(f64, f64)> {
            let n = idx.len() as f64;
            let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
            for &i in idx {
                let (x, y) = self.points[i];
                sx += x;
                sy += y;
                sxx += x * x;
                sxy += x * y;
            }
            let det = n * sxx - sx * sx;
            (det.abs() > 1e-12).then(|| {
                let a = (n * sxy - sx * sy) / det;
                (a, (sy - a * sx) / n)
            })
        }
        fn residual_sq(&self, m: &(f64, f64), i: usize) -> f64 {
            let (x, y) = self.points[i];
            (y - (m.0 * x + m.1)).powi(2)
        }
    }

    #[test]
    fn finds_line_among_outliers_and_is_deterministic() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut points = Vec::new();
        for i in 0..200 {
            let x = f64::from(i) * 0.1;
            if i % 3 == 0 {
                points.push((x, rng.random_range(-50.0..50.0)));
            } else {
                points.push((x, 2.0 * x - 1.0 + rng.random_range(-0.05..0.05)));
            }
        }
        let est = LineEstimator { points };
        let opts = RansacOptions {
            threshold: 0.2,
            ..Default::default()
        };
        let a = run_lo_ransac(&est, &opts).expect("line");
        let b = run_lo_ransac(&est, &opts).expect("line");
        assert_eq!(a.inliers, b.inliers);
        assert!(
            (a.model.0 - 2.0).abs() < 0.01 && (a.model.1 + 1.0).abs() < 0.05,
            "{:?}",
            a.model
        );
        // Every inlier is a true inlier (index not divisible by 3, up to chance hits of outliers).
        let false_inliers = a.inliers.iter().filter(|&&i| i % 3 == 0).count();
        assert!(false_inliers <= 2, "{false_inliers}");
        assert!(a.inliers.len() >= 130);
    }

    #[test]
    fn too_few_points_is_an_error() {
        let est = LineEstimator {
            points: vec![(0.0, 0.0)],
        };
        assert!(matches!(
            run_lo_ransac(&est, &RansacOptions::default()),
            Err(RansacError::TooFewData { found: 1, required: 2 })
        ));
    }

    #[test]
    fn required_trials_shrink_with_inlier_ratio() {
        let hi = required_trials(0.9, 7, 0.9999, 10_000);
        let lo = required_trials(0.5, 7, 0.9999, 10_000);
        assert!(hi < lo && lo < 10_000, "{hi} {lo}");
        assert_eq!(required_trials(1.0, 7, 0.9999, 10_000), 1);
    }
}
