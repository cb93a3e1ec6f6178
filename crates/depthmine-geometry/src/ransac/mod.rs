//! One generic LO-RANSAC loop for every estimator (kornia-3d / COLMAP style):
//! an estimator says its minimal sample size, how to fit minimal and
//! non-minimal samples, and how to measure a residual; the driver does
//! sampling, MSAC scoring, local optimisation and adaptive termination.

mod driver;
mod sampler;

pub use driver::{run_lo_ransac, RansacError, RansacOptions};
pub use sampler::UniformSampler;

/// A model that RANSAC can estimate.
pub trait Estimator {
    /// What the estimator fits (e.g. a fundamental matrix).
    type Model: Clone;

    /// Number of data points (indices `0..num_data()`).
    fn num_data(&self) -> usize;

    /// Size of a minimal sample.
    fn min_sample_size(&self) -> usize;

    /// Models through the minimal sample `sample` (zero or more), appended to `out`.
    fn fit_minimal(&self, sample: &[usize], out: &mut Vec<Self::Model>);

    /// A least-squares model through `indices` (more than a minimal sample), if one exists.
    fn fit_nonminimal(&self, indices: &[usize]) -> Option<Self::Model>;

    /// Squared residual of data point `index` under `model`, in squared threshold units.
    fn residual_sq(&self, model: &Self::Model, index: usize) -> f64;

    /// MSAC score (Σ min(r², t²)) and inlier count of `model`, or `None` as soon as the
    /// score exceeds `bail_above`. Estimators may override it with a vectorised kernel.
    fn score(&self, model: &Self::Model, threshold_sq: f64, bail_above: f64) -> Option<(f64, usize)> {
        let mut score = 0.0;
        let mut inliers = 0;
        for i in 0..self.num_data() {
            let r = self.residual_sq(model, i);
            if r < threshold_sq {
                score += r;
                inliers += 1;
            } else {
                score += threshold_sq;
            }
            if score > bail_above {
                return None;
            }
        }
        Some((score, inliers))
    }
}
