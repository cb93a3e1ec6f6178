//! Seeded synthetic two-view scenes with known K, R, t, for tests and the
//! benchmark: random 3-D points seen by two cameras, Gaussian pixel noise,
//! and outliers placed uniformly in image 2 at a Sampson distance of at least
//! [`MIN_OUTLIER_EPIPOLAR_PX`] from the true epipolar geometry.

use nalgebra::{Point2, Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::types::{ImageSize, Match, RigidTransform};

/// The camera motion between the two frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    /// Translation in a random direction plus the rotation that keeps the scene in view (and a random tilt).
    General,
    /// Translation along the optical axis, with a small random rotation (1°–4°).
    Forward,
    /// Pure translation along the x axis (a rectified stereo pair).
    Sideways,
    /// Rotation only, with a baseline 10⁻⁴ of the scene depth.
    NearPureRotation,
}

impl Motion {
    /// Every motion.
    pub const ALL: [Motion; 4] = [
        Motion::General,
        Motion::Forward,
        Motion::Sideways,
        Motion::NearPureRotation,
    ];

    /// Its name in benchmark tables.
    pub fn name(&self) -> &'static str {
        match self {
            Motion::General => "general",
            Motion::Forward => "forward",
            Motion::Sideways => "sideways",
            Motion::NearPureRotation => "near_pure_rotation",
        }
    }
}

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SceneOptions {
    /// Image size.
    pub size: ImageSize,
    /// Horizontal field of view, degrees.
    pub hfov_deg: f64,
    /// Matches to generate (before outliers are mixed in).
    pub num_matches: usize,
    /// Fraction of matches replaced by outliers, in [0, 1).
    pub outlier_ratio: f64,
    /// Standard deviation of the pixel noise added to every coordinate of the inliers.
    pub noise_px: f64,
    /// Camera motion.
    pub motion: Motion,
    /// Depth range of the points in camera 1 (scene units).
    pub min_depth: f64,
    /// See `min_depth`.
    pub max_depth: f64,
    /// Baseline as a fraction of the mean depth (ignored for near-pure rotation).
    pub baseline_fraction: f64,
    /// Seed of every random choice.
    pub seed: u64,
}

impl Default for SceneOptions {
    fn default() -> Self {
        Self {
            size: ImageSize::new(640, 480),
            hfov_deg: 60.0,
            num_matches: 1000,
            outlier_ratio: 0.0,
            noise_px: 0.0,
            motion: Motion::General,
            min_depth: 3.0,
            max_depth: 12.0,
            baseline_fraction: 0.12,
            seed: 0,
        }
    }
}

/// A generated scene with its ground truth.
#[derive(Debug, Clone)]
pub struct SyntheticScene {
    /// The options it was made with.
    pub options: SceneOptions,
    /// The true focal length, pixels.
    pub focal_px: f64,
    /// The true pose.
    pub cam2_from_cam1: RigidTransform,
    /// The matches (inliers and outliers, shuffled).
    pub matches: Vec<Match>,
    /// `true` for matches replaced by outliers.
    pub is_outlier: Vec<bool>,
    /// Ground-truth depth in camera 1 and 2 of each inlier (NaN for outliers).
    pub depth_in_cam1: Vec<f64>,
    /// True depth of each match's point in camera 2 (NaN for an outlier).
    pub depth_in_cam2: Vec<f64>,
}

/// Outliers are at least this far (Sampson distance, px) from the true epipolar geometry.
pub const MIN_OUTLIER_EPIPOLAR_PX: f64 = 5.0;

fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

fn random_rotation(rng: &mut ChaCha8Rng, min_deg: f64, max_deg: f64) -> Rotation3<f64> {
    let axis = Unit::new_normalize(random_unit(rng));
    Rotation3::from_axis_angle(&axis, rng.random_range(min_deg..=max_deg).to_radians())
}

/// world_from_cam rotation of a camera at `centre` looking at `target` (y of the image stays roughly down).
fn look_at(centre: &Vector3<f64>, target: &Vector3<f64>) -> Rotation3<f64> {
    let z = (target - centre).normalize();
    let down = Vector3::new(0.0, 1.0, 0.0);
    let x = down.cross(&z).normalize();
    let y = z.cross(&x);
    Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]))
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    // Box–Muller; avoids a dependency on rand_distr for one distribution.
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

impl SyntheticScene {
    /// Generates a scene; deterministic per `options.seed`.
    pub fn generate(options: SceneOptions) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
        let size = options.size;
        let focal_px = size.focal_px_for_hfov(options.hfov_deg.to_radians());
        let pp = size.principal_point();
        let mean_depth = 0.5 * (options.min_depth + options.max_depth);
        let baseline = options.baseline_fraction * mean_depth;
        let target = Vector3::new(0.0, 0.0, mean_depth);
        // world = camera 1.
        let world_from_cam2 = match options.motion {
            Motion::General => {
                let centre = random_unit(&mut rng) * baseline;
                let rotation = look_at(&centre, &target) * random_rotation(&mut rng, 0.0, 4.0);
                RigidTransform {
                    rotation: *rotation.matrix(),
                    translation: centre,
                }
            }
            Motion::Forward => {
                let centre = Vector3::new(0.0, 0.0, baseline);
                RigidTransform {
                    rotation: *random_rotation(&mut rng, 1.0, 4.0).matrix(),
                    translation: centre,
                }
            }
            Motion::Sideways => RigidTransform {
                rotation: nalgebra::Matrix3::identity(),
                translation: Vector3::new(baseline, 0.0, 0.0),
            },
            Motion::NearPureRotation => {
                let centre = random_unit(&mut rng) * (1e-4 * mean_depth);
                RigidTransform {
                    rotation: *random_rotation(&mut rng, 3.0, 10.0).matrix(),
                    translation: centre,
                }
            }
        };
        let mut cam2_from_cam1 = world_from_cam2.inverse();
        let t_norm = cam2_from_cam1.translation.norm();
        let in_image = |p: &Point2<f64>| {
            p.x >= 0.0 && p.y >= 0.0 && p.x <= f64::from(size.width) - 1.0 && p.y <= f64::from(size.height) - 1.0
        };
        let mut matches = Vec::with_capacity(options.num_matches);
        let mut depth1 = Vec::with_capacity(options.num_matches);
        let mut depth2 = Vec::with_capacity(options.num_matches);
        let mut attempts = 0usize;
        while matches.len() < options.num_matches && attempts < 1000 * options.num_matches.max(1) {
            attempts += 1;
            let px = Point2::new(
                rng.random_range(0.0..f64::from(size.width) - 1.0),
                rng.random_range(0.0..f64::from(size.height) - 1.0),
            );
            let z = rng.random_range(options.min_depth..options.max_depth);
            let x_cam1 = Vector3::new((px.x - pp.x) / focal_px * z, (px.y - pp.y) / focal_px * z, z);
            let x_cam2 = cam2_from_cam1.transform_point(&x_cam1);
            if x_cam2.z <= 0.1 {
                continue;
            }
            let px2 = Point2::new(
                pp.x + focal_px * x_cam2.x / x_cam2.z,
                pp.y + focal_px * x_cam2.y / x_cam2.z,
            );
            if !in_image(&px2) {
                continue;
            }
            matches.push(Match {
                point_in_image1: px,
                point_in_image2: px2,
            });
            depth1.push(z);
            depth2.push(x_cam2.z);
        }
        // Noise, clamped so observations stay inside the image.
        let clamp = |p: Point2<f64>| {
            Point2::new(
                p.x.clamp(0.0, f64::from(size.width) - 1.0),
                p.y.clamp(0.0, f64::from(size.height) - 1.0),
            )
        };
        if options.noise_px > 0.0 {
            for m in &mut matches {
                let n = [
                    gaussian(&mut rng),
                    gaussian(&mut rng),
                    gaussian(&mut rng),
                    gaussian(&mut rng),
                ]
                .map(|g| g * options.noise_px);
                m.point_in_image1 = clamp(Point2::new(m.point_in_image1.x + n[0], m.point_in_image1.y + n[1]));
                m.point_in_image2 = clamp(Point2::new(m.point_in_image2.x + n[2], m.point_in_image2.y + n[3]));
            }
        }
        let k_inv = nalgebra::Matrix3::new(
            1.0 / focal_px,
            0.0,
            -pp.x / focal_px,
            0.0,
            1.0 / focal_px,
            -pp.y / focal_px,
            0.0,
            0.0,
            1.0,
        );
        let true_fundamental = k_inv.transpose() * crate::essential::essential_from_pose(&cam2_from_cam1) * k_inv;
        let mut is_outlier = vec![false; matches.len()];
        let num_outliers = (options.outlier_ratio * matches.len() as f64).round() as usize;
        let mut made = 0;
        while made < num_outliers {
            let i = rng.random_range(0..matches.len());
            if is_outlier[i] {
                continue;
            }
            let p2 = Point2::new(
                rng.random_range(0.0..f64::from(size.width) - 1.0),
                rng.random_range(0.0..f64::from(size.height) - 1.0),
            );
            // A random point that lands on (or near) the true epipolar line is geometrically
            // an inlier; a real outlier violates the true geometry by a clear margin.
            if crate::fundamental::sampson_distance(&true_fundamental, &matches[i].point_in_image1, &p2)
                < MIN_OUTLIER_EPIPOLAR_PX
            {
                continue;
            }
            matches[i].point_in_image2 = p2;
            is_outlier[i] = true;
            depth1[i] = f64::NAN;
            depth2[i] = f64::NAN;
            made += 1;
        }
        if t_norm > 0.0 {
            cam2_from_cam1.translation /= t_norm;
        }
        Self {
            options,
            focal_px,
            cam2_from_cam1,
            matches,
            is_outlier,
            depth_in_cam1: depth1,
            depth_in_cam2: depth2,
        }
    }
}
