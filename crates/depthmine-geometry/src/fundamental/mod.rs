//! Fundamental matrix estimation with an outlier-free inlier set
//! (docs/architecture.md §4 steps 1–2):
//!
//! ```text
//! matches ─► LO-RANSAC (7-point minimal, 8-point LO, Sampson px threshold)
//!         ─► Sampson-weighted 8-point refit, iterated to a fixed point
//!         ─► graded final fit: Tukey-weighted 8-point over a band of a few noise
//!            sigmas (at least the threshold, at most `final_band` thresholds),
//!            inliers re-classified at the threshold
//!            (policy `subset`), or all-or-nothing (policy `strict`)
//! ```
//!
//! Why the graded fit: when the noise is as large as the threshold, a fit to the
//! matches within the threshold is a fit to a truncated sample that the current F
//! chose, and it stays near that F; weights that fall smoothly to zero a few noise
//! sigmas out (as MAGSAC++ does by marginalising the noise scale) use the whole
//! noise distribution of the inliers. The band follows the noise (σ from the fixed
//! point's median Sampson distance) so that with precise matches it stays at the
//! threshold: a fixed wide band lets near-epipolar mismatches of real footage pull
//! F. The returned set is still exactly the matches within the threshold of the
//! returned F (zero outliers).

mod eight_point;
mod normalization;
mod sampson;
mod seven_point;

pub use eight_point::{eight_point, eight_point_weighted, enforce_rank2};
pub use normalization::{scale_to_unit_frobenius, Normalization};
pub(crate) use sampson::epipolar_residual;
pub use sampson::{sampson_correct, sampson_distance, sampson_distance_sq};
pub use seven_point::{real_cubic_roots, seven_point};

use nalgebra::{Matrix3, Point2};
use serde::{Deserialize, Serialize};

use crate::error::{InputError, Rejection, TwoViewError};
use crate::ransac::{run_lo_ransac, Estimator, RansacError, RansacOptions};
use crate::types::Match;

/// Which minimal solver seeds RANSAC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MinimalSolver {
    /// Seven correspondences, up to three solutions (fewer trials at a given outlier ratio).
    #[default]
    SevenPoint,
    /// Normalised eight-point on eight correspondences.
    EightPoint,
}

/// How the final inlier set must relate to the input matches (paper §3.1: zero outliers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OutlierPolicy {
    /// Keep exactly the final inlier set, refitted until every kept match is an inlier
    /// of the F fitted to the kept set.
    #[default]
    Subset,
    /// Reject the pair unless every input match is an inlier.
    Strict,
}

/// Options of [`estimate_fundamental`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FundamentalOptions {
    /// RANSAC options; `threshold` is the Sampson distance in pixels (default 1.0).
    pub ransac: RansacOptions,
    /// Default: seven-point.
    pub minimal_solver: MinimalSolver,
    /// Default: subset.
    pub outlier_policy: OutlierPolicy,
    /// Sampson-weighted 8-point fits per fixed-point round (iteratively reweighted, warm-started). Default 2.
    pub reweight_iterations: usize,
    /// Maximum refit/re-classify rounds before the inlier set is only allowed to shrink. Default 20.
    pub max_fixed_point_iterations: usize,
    /// Fewest inliers accepted. Default 15.
    pub min_inliers: usize,
    /// Largest half-width of the graded final fit, in thresholds: matches with a Sampson
    /// distance below the band are weighted by Tukey's biweight. 0 turns the graded fit off
    /// (the fixed point's F is returned). Default 3.
    pub final_band: f64,
    /// The band's half-width in noise sigmas (σ = median Sampson distance of the fixed point's
    /// inliers / 0.6745), clamped to [threshold, `final_band` · threshold]. Default 4.
    pub final_band_sigmas: f64,
    /// Reweighting rounds of the graded final fit. Default 3.
    pub final_iterations: usize,
}

impl Default for FundamentalOptions {
    fn default() -> Self {
        Self {
            ransac: RansacOptions::default(),
            minimal_solver: MinimalSolver::default(),
            outlier_policy: OutlierPolicy::default(),
            reweight_iterations: 2,
            max_fixed_point_iterations: 20,
            min_inliers: 15,
            final_band: 3.0,
            final_band_sigmas: 4.0,
            final_iterations: 3,
        }
    }
}

/// A fundamental matrix with its outlier-free inlier set.
#[derive(Debug, Clone, PartialEq)]
pub struct FundamentalEstimate {
    /// `x2ᵀ F x1 = 0`, pixel coordinates, rank 2, unit Frobenius norm.
    pub fundamental: Matrix3<f64>,
    /// Indices into the input matches, ascending; each is an inlier of `fundamental`.
    pub inliers: Vec<usize>,
    /// RANSAC trials drawn.
    pub ransac_trials: usize,
    /// Inliers of the RANSAC model before the fixed-point refit.
    pub ransac_inliers: usize,
    /// Refit rounds until the inlier set was a fixed point.
    pub fixed_point_iterations: usize,
}

/// The RANSAC view of the correspondences.
struct FundamentalEstimator<'a> {
    points1: &'a [Point2<f64>],
    points2: &'a [Point2<f64>],
    normalized1: Vec<Point2<f64>>,
    normalized2: Vec<Point2<f64>>,
    norm1: Normalization,
    norm2: Normalization,
    solver: MinimalSolver,
    /// Structure-of-arrays copy of the pixel coordinates for the vectorised score.
    soa: [Vec<f64>; 4],
}

impl<'a> FundamentalEstimator<'a> {
    fn new(points1: &'a [Point2<f64>], points2: &'a [Point2<f64>], solver: MinimalSolver) -> Self {
        let norm1 = Normalization::fit(points1.iter());
        let norm2 = Normalization::fit(points2.iter());
        Self {
            normalized1: points1.iter().map(|p| norm1.apply(p)).collect(),
            normalized2: points2.iter().map(|p| norm2.apply(p)).collect(),
            soa: [
                points1.iter().map(|p| p.x).collect(),
                points1.iter().map(|p| p.y).collect(),
                points2.iter().map(|p| p.x).collect(),
                points2.iter().map(|p| p.y).collect(),
            ],
            points1,
            points2,
            norm1,
            norm2,
            solver,
        }
    }
}

impl Estimator for FundamentalEstimator<'_> {
    type Model = Matrix3<f64>;

    fn num_data(&self) -> usize {
        self.points1.len()
    }

    fn min_sample_size(&self) -> usize {
        match self.solver {
            MinimalSolver::SevenPoint => 7,
            MinimalSolver::EightPoint => 8,
        }
    }

    fn fit_minimal(&self, sample: &[usize], out: &mut Vec<Matrix3<f64>>) {
        match self.solver {
            MinimalSolver::SevenPoint => {
                let n1: [Point2<f64>; 7] = std::array::from_fn(|k| self.normalized1[sample[k]]);
                let n2: [Point2<f64>; 7] = std::array::from_fn(|k| self.normalized2[sample[k]]);
                seven_point::seven_point_normalized(&n1, &n2, &self.norm1, &self.norm2, out);
            }
            MinimalSolver::EightPoint => {
                if let Some(f) = self.fit_nonminimal(sample) {
                    out.push(f);
                }
            }
        }
    }

    fn fit_nonminimal(&self, indices: &[usize]) -> Option<Matrix3<f64>> {
        let p1: Vec<_> = indices.iter().map(|&i| self.points1[i]).collect();
        let p2: Vec<_> = indices.iter().map(|&i| self.points2[i]).collect();
        eight_point(&p1, &p2)
    }

    fn residual_sq(&self, model: &Matrix3<f64>, index: usize) -> f64 {
        sampson_distance_sq(model, &self.points1[index], &self.points2[index])
    }

    fn score(&self, model: &Matrix3<f64>, threshold_sq: f64, bail_above: f64) -> Option<(f64, usize)> {
        // Chunks of branch-free arithmetic the compiler vectorises; the bail-out is checked per chunk.
        const CHUNK: usize = 64;
        let f = model;
        let [xs1, ys1, xs2, ys2] = &self.soa;
        let mut score = 0.0;
        let mut inliers = 0usize;
        let n = xs1.len();
        let mut start = 0;
        while start < n {
            let end = (start + CHUNK).min(n);
            let mut chunk_score = 0.0;
            let mut chunk_inliers = 0usize;
            for i in start..end {
                let (x1, y1, x2, y2) = (xs1[i], ys1[i], xs2[i], ys2[i]);
                let l2x = f[(0, 0)] * x1 + f[(0, 1)] * y1 + f[(0, 2)];
                let l2y = f[(1, 0)] * x1 + f[(1, 1)] * y1 + f[(1, 2)];
                let l2z = f[(2, 0)] * x1 + f[(2, 1)] * y1 + f[(2, 2)];
                let l1x = f[(0, 0)] * x2 + f[(1, 0)] * y2 + f[(2, 0)];
                let l1y = f[(0, 1)] * x2 + f[(1, 1)] * y2 + f[(2, 1)];
                let r = x2 * l2x + y2 * l2y + l2z;
                let denom = l2x * l2x + l2y * l2y + l1x * l1x + l1y * l1y;
                let d = r * r / denom;
                let inlier = d < threshold_sq;
                chunk_score += if inlier { d } else { threshold_sq };
                chunk_inliers += usize::from(inlier);
            }
            score += chunk_score;
            inliers += chunk_inliers;
            if score > bail_above {
                return None;
            }
            start = end;
        }
        Some((score, inliers))
    }
}

/// Least-squares F on `indices` by Sampson-weighted 8-point: weights 1/‖∇(x2ᵀFx1)‖² under the
/// previous estimate turn the algebraic error into the Sampson error. Starts from `previous`
/// when given (each fixed-point round warm-starts from the last), else from a plain 8-point fit.
fn refit(
    points1: &[Point2<f64>],
    points2: &[Point2<f64>],
    indices: &[usize],
    previous: Option<&Matrix3<f64>>,
    reweight_iterations: usize,
) -> Option<Matrix3<f64>> {
    let p1: Vec<_> = indices.iter().map(|&i| points1[i]).collect();
    let p2: Vec<_> = indices.iter().map(|&i| points2[i]).collect();
    let mut f = match previous {
        Some(f) => *f,
        None => eight_point(&p1, &p2)?,
    };
    let mut weights = vec![0.0; p1.len()];
    for _ in 0..reweight_iterations.max(1) {
        for ((w, a), b) in weights.iter_mut().zip(&p1).zip(&p2) {
            let g = epipolar_residual(&f, a, b).gradient_sq;
            *w = if g > 1e-300 { 1.0 / g } else { 0.0 };
        }
        match eight_point_weighted(&p1, &p2, Some(&weights)) {
            Some(next) => f = next,
            None => break,
        }
    }
    Some(f)
}

fn inliers_of(f: &Matrix3<f64>, points1: &[Point2<f64>], points2: &[Point2<f64>], threshold_sq: f64) -> Vec<usize> {
    (0..points1.len())
        .filter(|&i| sampson_distance_sq(f, &points1[i], &points2[i]) < threshold_sq)
        .collect()
}

/// The half-width (px) of the graded fit's band for the inliers `kept` of `f` (module docs).
fn graded_band_px(
    f: &Matrix3<f64>,
    points1: &[Point2<f64>],
    points2: &[Point2<f64>],
    kept: &[usize],
    options: &FundamentalOptions,
) -> f64 {
    let threshold = options.ransac.threshold;
    let mut d: Vec<f64> = kept
        .iter()
        .map(|&i| sampson_distance(f, &points1[i], &points2[i]))
        .collect();
    d.sort_by(f64::total_cmp);
    // The median of |N(0, σ²)| is 0.6745 σ (the inliers are truncated at the threshold, so this
    // underestimates σ when the noise reaches it; the upper clamp bounds the band anyway).
    let sigma = d.get(d.len() / 2).copied().unwrap_or(0.0) / 0.6745;
    let widest = options.final_band * threshold;
    (options.final_band_sigmas * sigma).clamp(threshold.min(widest), widest)
}

/// The graded final fit (module docs): Tukey-weighted, Sampson-normalised 8-point over every
/// match within `band_px` of the current F, `iterations` times, starting at `start`.
/// `None` when a round has fewer than 8 weighted matches or no solution.
fn graded_fit(
    points1: &[Point2<f64>],
    points2: &[Point2<f64>],
    start: &Matrix3<f64>,
    band_px: f64,
    iterations: usize,
) -> Option<Matrix3<f64>> {
    let cutoff_sq = band_px * band_px;
    let mut f = *start;
    let (mut p1, mut p2, mut weights) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..iterations {
        p1.clear();
        p2.clear();
        weights.clear();
        for (a, b) in points1.iter().zip(points2) {
            let e = epipolar_residual(&f, a, b);
            let g = e.gradient_sq;
            if g <= 1e-300 {
                continue;
            }
            let d_sq = e.residual * e.residual / g;
            if d_sq < cutoff_sq {
                let u = 1.0 - d_sq / cutoff_sq;
                p1.push(*a);
                p2.push(*b);
                weights.push(u * u / g);
            }
        }
        f = eight_point_weighted(&p1, &p2, Some(&weights))?;
    }
    Some(f)
}

/// Refits F on its inliers and re-classifies every match until the inlier set is a fixed
/// point; if that has not happened after `max_fixed_point_iterations` rounds (oscillation),
/// the set may only shrink, which must terminate. Returns F, the set and the rounds, or the
/// size of the set when it fell below `min_inliers` (or F could not be refitted).
fn fixed_point_inliers(
    points1: &[Point2<f64>],
    points2: &[Point2<f64>],
    start: Matrix3<f64>,
    start_inliers: &[usize],
    options: &FundamentalOptions,
) -> Result<(Matrix3<f64>, Vec<usize>, usize), usize> {
    let threshold_sq = options.ransac.threshold * options.ransac.threshold;
    let mut kept = start_inliers.to_vec();
    let mut fundamental = start;
    let mut rounds = 0;
    let mut shrink_only = false;
    loop {
        if kept.len() < options.min_inliers {
            return Err(kept.len());
        }
        rounds += 1;
        fundamental =
            refit(points1, points2, &kept, Some(&fundamental), options.reweight_iterations).ok_or(kept.len())?;
        let next: Vec<usize> = if shrink_only {
            kept.iter()
                .copied()
                .filter(|&i| sampson_distance_sq(&fundamental, &points1[i], &points2[i]) < threshold_sq)
                .collect()
        } else {
            inliers_of(&fundamental, points1, points2, threshold_sq)
        };
        if next == kept {
            return Ok((fundamental, kept, rounds));
        }
        shrink_only |= rounds >= options.max_fixed_point_iterations;
        kept = next;
    }
}

/// Estimates F from `matches` under `options.outlier_policy`.
pub fn estimate_fundamental(
    matches: &[Match],
    options: &FundamentalOptions,
) -> Result<FundamentalEstimate, TwoViewError> {
    const MIN_MATCHES: usize = 8;
    if options.min_inliers < MIN_MATCHES {
        return Err(InputError::InvalidOptions("min_inliers must be at least 8").into());
    }
    if !(options.final_band.is_finite() && options.final_band >= 0.0) {
        return Err(InputError::InvalidOptions("final_band must be finite and non-negative").into());
    }
    if !(options.final_band_sigmas.is_finite() && options.final_band_sigmas >= 0.0) {
        return Err(InputError::InvalidOptions("final_band_sigmas must be finite and non-negative").into());
    }
    if matches.len() < MIN_MATCHES {
        return Err(Rejection::TooFewMatches {
            found: matches.len(),
            required: MIN_MATCHES,
        }
        .into());
    }
    let points1: Vec<_> = matches.iter().map(|m| m.point_in_image1).collect();
    let points2: Vec<_> = matches.iter().map(|m| m.point_in_image2).collect();
    let estimator = FundamentalEstimator::new(&points1, &points2, options.minimal_solver);
    let ransac = run_lo_ransac(&estimator, &options.ransac).map_err(|e| match e {
        RansacError::TooFewData { found, required } => Rejection::TooFewMatches { found, required }.into(),
        RansacError::InvalidOptions(why) => TwoViewError::from(InputError::InvalidOptions(why)),
        RansacError::NoModel { trials } => Rejection::RansacFailed { trials }.into(),
    })?;
    let too_few = |found: usize| {
        TwoViewError::from(Rejection::TooFewInliers {
            found,
            required: options.min_inliers,
        })
    };

    let (mut fundamental, mut kept, rounds) =
        fixed_point_inliers(&points1, &points2, ransac.model, &ransac.inliers, options).map_err(too_few)?;
    if options.final_band > 0.0 && options.final_iterations > 0 {
        let threshold = options.ransac.threshold;
        let band_px = graded_band_px(&fundamental, &points1, &points2, &kept, options);
        if let Some(graded) = graded_fit(&points1, &points2, &fundamental, band_px, options.final_iterations) {
            let graded_inliers = inliers_of(&graded, &points1, &points2, threshold * threshold);
            // Keep the fixed point when the graded F would lose the pair.
            if graded_inliers.len() >= options.min_inliers {
                fundamental = graded;
                kept = graded_inliers;
            }
        }
    }
    if kept.len() < options.min_inliers {
        return Err(too_few(kept.len()));
    }
    if options.outlier_policy == OutlierPolicy::Strict && kept.len() != matches.len() {
        return Err(Rejection::OutliersPresent {
            outliers: matches.len() - kept.len(),
            total: matches.len(),
        }
        .into());
    }
    Ok(FundamentalEstimate {
        fundamental,
        inliers: kept,
        ransac_trials: ransac.num_trials,
        ransac_inliers: ransac.inliers.len(),
        fixed_point_iterations: rounds,
    })
}
