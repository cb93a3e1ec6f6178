//! Seeded uniform sampler of distinct indices for RANSAC.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Draws `k` distinct indices from `0..n` uniformly; deterministic per seed.
#[derive(Debug, Clone)]
pub struct UniformSampler {
    rng: ChaCha8Rng,
    n: usize,
}

impl UniformSampler {
    /// A sampler of `n` data points, seeded.
    pub fn new(n: usize, seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            n,
        }
    }

    /// Fills `out` with `out.len()` distinct indices (rejection sampling: k ≪ n here).
    pub fn sample(&mut self, out: &mut [usize]) {
        debug_assert!(out.len() <= self.n);
        let mut filled = 0;
        while filled < out.len() {
            let candidate = self.rng.random_range(0..self.n);
            if !out[..filled].contains(&candidate) {
                out[filled] = candidate;
                filled += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_distinct_in_range_and_deterministic() {
        let mut a = UniformSampler::new(10, 7);
        let mut b = UniformSampler::new(10, 7);
        let mut sa = [0usize; 7];
        let mut sb = [0usize; 7];
        for _ in 0..100 {
            a.sample(&mut sa);
            b.sample(&mut sb);
            assert_eq!(sa, sb);
            let mut sorted = sa;
            sorted.sort_unstable();
            assert!(sorted.windows(2).all(|w| w[0] < w[1]));
            assert!(sorted.iter().all(|&i| i < 10));
        }
    }
}
