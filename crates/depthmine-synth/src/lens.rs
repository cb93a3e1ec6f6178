//! The synthetic camera's departures from a global-shutter pinhole, as real cameras have them:
//! radial lens distortion and a rolling shutter. Both are off by default; when on, each
//! sequence draws its own amounts from a stream of its seed that nothing else uses, so the
//! scene, path and photometry of a seed stay those of the pinhole render.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Index of the lens's random stream under the sequence seed (`seed::indexed`).
const LENS_STREAM: u64 = 0x4c45_4e53; // "LENS"

/// A sequence's lens and shutter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lens {
    /// Radial distortion, as an undistortion polynomial: the ray through the normalised pixel
    /// m = (pixel − principal point) / focal is (m·(1 + k1·|m|²), 1). Positive: barrel (the
    /// image edges hold more of the scene than a pinhole's), negative: pincushion. 0: pinhole.
    pub k1: f64,
    /// Rolling shutter: the rows are read top to bottom over this many frame intervals, the
    /// middle row at the frame's own time (so its pose is the frame's pose). 0: global shutter.
    pub readout_frames: f64,
}

impl Lens {
    /// A global-shutter pinhole (the default).
    pub const PINHOLE: Lens = Lens {
        k1: 0.0,
        readout_frames: 0.0,
    };

    /// The lens of the sequence of `seed`: k1 uniform in [−`k1_max`, `k1_max`], the readout
    /// uniform in [0, `readout_max_frames`]. Both are drawn whatever the bounds, so turning one
    /// on does not change the other's draw.
    pub fn draw(seed: u64, k1_max: f64, readout_max_frames: f64) -> Lens {
        let mut rng = ChaCha8Rng::seed_from_u64(depthmine_dataset::seed::indexed(seed, LENS_STREAM));
        let (u, v): (f64, f64) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
        Lens {
            // Off means +0, not 0 × a negative draw (−0, which scenario.json would print).
            k1: if k1_max > 0.0 { k1_max * (2.0 * u - 1.0) } else { 0.0 },
            readout_frames: readout_max_frames * v,
        }
    }

    /// Whether rows are exposed at different times.
    pub fn is_rolling(&self) -> bool {
        self.readout_frames != 0.0
    }

    /// The ray direction (x, y; z = 1) in the camera frame through normalised pixel (`mx`, `my`).
    pub fn ray(&self, mx: f64, my: f64) -> (f64, f64) {
        if self.k1 == 0.0 {
            return (mx, my); // bit-exact pinhole, as rendered before lenses existed
        }
        let s = 1.0 + self.k1 * (mx * mx + my * my);
        (mx * s, my * s)
    }

    /// The time, in frames, at which row `y` of frame `k` (of `height` rows) is exposed.
    pub fn row_time(&self, k: usize, y: usize, height: usize) -> f64 {
        if !self.is_rolling() || height < 2 {
            return k as f64;
        }
        k as f64 + self.readout_frames * (y as f64 / (height - 1) as f64 - 0.5)
    }

    /// Whether the undistortion stays one-to-one out to normalised radius² `r2_max` (the image
    /// corners): d/dr [r·(1 + k1·r²)] = 1 + 3·k1·r² > 0.
    pub fn is_monotone_to(&self, r2_max: f64) -> bool {
        1.0 + 3.0 * self.k1 * r2_max > 0.0
    }
}

impl Default for Lens {
    fn default() -> Self {
        Self::PINHOLE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pinhole_is_bit_exact_and_draws_are_independent() {
        assert_eq!(Lens::PINHOLE.ray(0.3, -0.7), (0.3, -0.7));
        assert_eq!(Lens::PINHOLE.row_time(5, 0, 240), 5.0);
        for seed in 0..20 {
            let off = Lens::draw(seed, 0.0, 0.0);
            assert!(
                off == Lens::PINHOLE && off.k1.is_sign_positive(),
                "seed {seed}: {off:?}"
            );
        }
        let both = Lens::draw(7, 0.1, 0.8);
        assert_eq!(
            Lens::draw(7, 0.1, 0.0).k1,
            both.k1,
            "the readout bound does not move k1"
        );
        assert_eq!(Lens::draw(7, 0.0, 0.8).readout_frames, both.readout_frames);
        assert!(both.k1.abs() <= 0.1 && (0.0..=0.8).contains(&both.readout_frames));
        assert_ne!(Lens::draw(8, 0.1, 0.8), both, "another seed, another lens");
    }

    #[test]
    fn barrel_spreads_edge_rays_and_rows_span_the_readout() {
        let lens = Lens {
            k1: 0.2,
            readout_frames: 0.5,
        };
        let (x, y) = lens.ray(0.5, 0.0);
        assert!((x - 0.5 * 1.05).abs() < 1e-12 && y == 0.0);
        assert_eq!(lens.ray(0.0, 0.0), (0.0, 0.0), "the centre is fixed");
        assert!((lens.row_time(10, 0, 101) - 9.75).abs() < 1e-12);
        assert!((lens.row_time(10, 50, 101) - 10.0).abs() < 1e-12);
        assert!((lens.row_time(10, 100, 101) - 10.25).abs() < 1e-12);
        assert!(Lens { k1: -0.1, ..lens }.is_monotone_to(2.2));
        assert!(!Lens { k1: -0.2, ..lens }.is_monotone_to(2.2));
    }
}
