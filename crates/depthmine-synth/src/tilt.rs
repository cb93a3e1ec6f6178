//! A sequence's camera held off level: a fixed pitch and roll on top of its path, as a handheld
//! or head-mounted camera looks down at a table or leans, where every path of the scenarios keeps
//! the camera level. Off by default; when on, each sequence draws its own from a stream of its
//! seed that nothing else uses, so the scene, path, photometry and lens stay those of the level
//! render.

use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Index of the tilt's random stream under the sequence seed (`seed::indexed`).
const TILT_STREAM: u64 = 0x5449_4c54; // "TILT"

/// A fixed rotation of the camera in its own frame: pitch about x (positive looks up, as y
/// points down), then roll about the optical axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tilt {
    /// About the camera's x axis, radians.
    pub pitch_rad: f64,
    /// About the camera's z axis, radians.
    pub roll_rad: f64,
}

impl Tilt {
    /// Level (the default): poses exactly those of the path.
    pub const LEVEL: Tilt = Tilt {
        pitch_rad: 0.0,
        roll_rad: 0.0,
    };

    /// The tilt of the sequence of `seed`: pitch uniform in ±`max_deg`, roll in ±`max_deg` / 2.
    pub fn draw(seed: u64, max_deg: f64) -> Tilt {
        if max_deg <= 0.0 {
            return Tilt::LEVEL;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(depthmine_dataset::seed::indexed(seed, TILT_STREAM));
        let (u, v): (f64, f64) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        Tilt {
            pitch_rad: (max_deg * u).to_radians(),
            roll_rad: (0.5 * max_deg * v).to_radians(),
        }
    }

    /// `path_from_cam`: applied after the path's own rotation (`world_from_cam = world_from_path · this`).
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::x_axis(), self.pitch_rad)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), self.roll_rad)
    }

    /// Whether the camera is level.
    pub fn is_level(&self) -> bool {
        *self == Tilt::LEVEL
    }
}

impl Default for Tilt {
    fn default() -> Self {
        Self::LEVEL
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_stay_in_bounds_and_off_is_level() {
        assert!(Tilt::draw(3, 0.0).is_level());
        assert_eq!(Tilt::LEVEL.rotation(), Rotation3::identity());
        let mut pitches = Vec::new();
        for seed in 0..200 {
            let t = Tilt::draw(seed, 30.0);
            assert!(t.pitch_rad.abs() <= 30f64.to_radians() && t.roll_rad.abs() <= 15f64.to_radians());
            pitches.push(t.pitch_rad);
        }
        // Both signs, spread over the range.
        assert!(pitches.iter().any(|p| *p > 20f64.to_radians()) && pitches.iter().any(|p| *p < -20f64.to_radians()));
        assert_eq!(Tilt::draw(7, 30.0), Tilt::draw(7, 30.0));
        assert_ne!(Tilt::draw(7, 30.0), Tilt::draw(8, 30.0));
        // Pitching up (positive) turns the optical axis towards −y, which is up.
        let axis = Tilt {
            pitch_rad: 0.3,
            roll_rad: 0.0,
        }
        .rotation()
            * Vector3::z();
        assert!(axis.y < 0.0 && (axis.y + 0.3f64.sin()).abs() < 1e-12);
    }
}
