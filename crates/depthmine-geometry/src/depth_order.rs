//! When two triangulated depths have an order worth writing down: the rule behind the miner's
//! relative-depth pairs (docs/architecture.md §6), shared with `qanet build-set`'s GT check of
//! the pairs a reconstruction would give, so both count the same pairs.

/// Two depths are ordered when ln(z_far / z_near) reaches both a fixed margin and
/// `uncertainty_sigmas` standard deviations of their triangulation uncertainty,
/// σ_z / z ≈ σ_px / (f · parallax) per point (points seen with little parallax need clearly
/// different depths).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthOrderRule {
    /// Smallest depth ratio (farther / closer). Default 1.02 (the paper's margin).
    pub min_depth_ratio: f64,
    /// Standard deviations of the pair's log-depth uncertainty the log ratio must exceed.
    /// Default 2; 0 leaves the margin alone.
    pub uncertainty_sigmas: f64,
    /// Image-point noise σ_px of that uncertainty, pixels. Default 0.5.
    pub point_noise_px: f64,
}

impl Default for DepthOrderRule {
    fn default() -> Self {
        Self {
            min_depth_ratio: 1.02,
            uncertainty_sigmas: 2.0,
            point_noise_px: 0.5,
        }
    }
}

impl DepthOrderRule {
    /// σ_z / z of a point triangulated at `tri_angle_deg` by cameras of focal `focal_px`.
    pub fn relative_sigma(&self, focal_px: f64, tri_angle_deg: f64) -> f64 {
        let parallax_rad = tri_angle_deg.to_radians().max(1e-9);
        self.point_noise_px / (focal_px.max(1e-9) * parallax_rad)
    }

    /// Whether depths `z_a`, `z_b` (> 0) with relative uncertainties `sigma_a`, `sigma_b` are
    /// ordered.
    pub fn is_ordered(&self, z_a: f64, sigma_a: f64, z_b: f64, sigma_b: f64) -> bool {
        let log_ratio = (z_a.max(z_b) / z_a.min(z_b)).ln();
        log_ratio
            >= self
                .min_depth_ratio
                .ln()
                .max(self.uncertainty_sigmas * sigma_a.hypot(sigma_b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_margin_and_the_uncertainty_both_apply() {
        let rule = DepthOrderRule::default();
        // Well triangulated (σ ≈ 0.5 / (500 · 0.17) ≈ 0.006): the 2 % margin decides.
        let s = rule.relative_sigma(500.0, 10.0);
        assert!(s < 0.01);
        assert!(rule.is_ordered(1.0, s, 1.03, s));
        assert!(rule.is_ordered(1.03, s, 1.0, s));
        assert!(!rule.is_ordered(1.0, s, 1.01, s));
        // Little parallax (0.5°: σ ≈ 0.11): 2 · hypot ≈ 0.32 in log depth is needed.
        let u = rule.relative_sigma(500.0, 0.5);
        assert!(!rule.is_ordered(1.0, u, 1.3, u));
        assert!(rule.is_ordered(1.0, u, 1.4, u));
        let margin_only = DepthOrderRule {
            uncertainty_sigmas: 0.0,
            ..rule
        };
        assert!(margin_only.is_ordered(1.0, u, 1.03, u));
    }
}
