//! Scenarios: what each synthetic sequence does to two-view SfM, and the
//! random scene, camera path and photometry that realise it.

use std::sync::Arc;

use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::lens::Lens;
use crate::scene::{Object, Shape};
use crate::texture::{Photo, Texture};
use crate::tilt::Tilt;

/// What a sequence is made to provoke.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Scenario {
    /// Handheld: translation in a random direction with panning and tilting.
    General,
    /// Walking forward, the epipole inside the image.
    Forward,
    /// Pure sideways translation (focal length unobservable).
    Sideways,
    /// Rotation about the camera centre (no parallax, no depth).
    PureRotation,
    /// A baseline of millimetres per frame.
    TinyBaseline,
    /// A few independently moving objects.
    MovingObjects,
    /// One large object close to the camera moving across the view.
    LargeMovingObject,
    /// Nearly uniform surfaces.
    LowTexture,
    /// Checkerboards and stripes.
    RepetitiveTexture,
    /// Exposure changes, sensor noise and blur.
    Photometric,
}

impl Scenario {
    /// Every scenario.
    pub const ALL: [Scenario; 10] = [
        Scenario::General,
        Scenario::Forward,
        Scenario::Sideways,
        Scenario::PureRotation,
        Scenario::TinyBaseline,
        Scenario::MovingObjects,
        Scenario::LargeMovingObject,
        Scenario::LowTexture,
        Scenario::RepetitiveTexture,
        Scenario::Photometric,
    ];

    /// Its name on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Scenario::General => "general",
            Scenario::Forward => "forward",
            Scenario::Sideways => "sideways",
            Scenario::PureRotation => "pure_rotation",
            Scenario::TinyBaseline => "tiny_baseline",
            Scenario::MovingObjects => "moving_objects",
            Scenario::LargeMovingObject => "large_moving_object",
            Scenario::LowTexture => "low_texture",
            Scenario::RepetitiveTexture => "repetitive_texture",
            Scenario::Photometric => "photometric",
        }
    }

    /// The scenario named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|s| s.name() == name)
    }
}

/// Per-frame photometric changes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Photometry {
    /// Exposure gain of frame k: 1 + amplitude·sin(k·rate + phase).
    pub gain_amplitude: f32,
    /// See `gain_amplitude`.
    pub gain_rate: f32,
    /// See `gain_amplitude`.
    pub gain_phase: f32,
    /// Standard deviation of additive Gaussian noise (intensity in [0, 1]).
    pub noise_sigma: f32,
    /// Passes of a 3×3 box blur.
    pub blur_passes: u32,
}

impl Photometry {
    /// No photometric change.
    pub const NONE: Photometry = Photometry {
        gain_amplitude: 0.0,
        gain_rate: 0.0,
        gain_phase: 0.0,
        noise_sigma: 0.0,
        blur_passes: 0,
    };
}

/// A camera trajectory: constant velocity and angular rates, plus a smooth wobble.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraPath {
    /// Translation per frame, metres.
    pub velocity_m: [f64; 3],
    /// Yaw (about y), pitch (about x) and roll (about z) per frame, radians.
    pub rates_rad: [f64; 3],
    /// Amplitude of a smooth positional wobble, metres.
    pub wobble_m: f64,
    /// Amplitude of a smooth angular wobble, radians.
    pub wobble_rad: f64,
}

impl CameraPath {
    /// `world_from_cam` rotation and camera centre at frame k.
    pub fn pose(&self, k: usize) -> (Rotation3<f64>, Vector3<f64>) {
        self.pose_at(k as f64)
    }

    /// The same at time `t`, in frames (between frames: a rolling shutter's rows).
    pub fn pose_at(&self, t: f64) -> (Rotation3<f64>, Vector3<f64>) {
        let w = |a: f64, b: f64| (0.37 * t + a).sin() * 0.6 + (0.23 * t + b).sin() * 0.4;
        let centre =
            Vector3::from(self.velocity_m) * t + Vector3::new(w(0.0, 1.0), w(2.0, 0.5), w(4.0, 3.0)) * self.wobble_m;
        let yaw = self.rates_rad[0] * t + w(1.0, 2.0) * self.wobble_rad;
        let pitch = self.rates_rad[1] * t + w(3.0, 1.5) * self.wobble_rad;
        let roll = self.rates_rad[2] * t + w(5.0, 0.2) * self.wobble_rad * 0.5;
        let rotation = Rotation3::from_axis_angle(&Vector3::y_axis(), yaw)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), pitch)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), roll);
        (rotation, centre)
    }
}

/// Everything random about one sequence, drawn from its seed.
#[derive(Debug, Clone)]
pub struct SceneSpec {
    /// The scenario.
    pub scenario: Scenario,
    /// Horizontal field of view, degrees.
    pub hfov_deg: f64,
    /// The room and what is in it.
    pub objects: Vec<Object>,
    /// The camera's trajectory.
    pub path: CameraPath,
    /// Exposure, noise and blur.
    pub photometry: Photometry,
    /// Lens distortion and rolling shutter ([`Lens::PINHOLE`] from [`draw_scene`]).
    pub lens: Lens,
    /// The camera's fixed pitch and roll on top of the path ([`Tilt::LEVEL`] from [`draw_scene`]).
    pub tilt: Tilt,
}

impl SceneSpec {
    /// `world_from_cam` rotation and camera centre at frame k: the path's pose, tilted.
    pub fn pose(&self, k: usize) -> (Rotation3<f64>, Vector3<f64>) {
        self.pose_at(k as f64)
    }

    /// The same at time `t`, in frames (a rolling shutter's rows).
    pub fn pose_at(&self, t: f64) -> (Rotation3<f64>, Vector3<f64>) {
        let (rotation, centre) = self.path.pose_at(t);
        if self.tilt.is_level() {
            return (rotation, centre); // bit-exact, as rendered before tilts existed
        }
        (rotation * self.tilt.rotation(), centre)
    }
}

fn colour(rng: &mut ChaCha8Rng, lo: f32, hi: f32) -> [f32; 3] {
    [
        rng.random_range(lo..hi),
        rng.random_range(lo..hi),
        rng.random_range(lo..hi),
    ]
}

fn texture(rng: &mut ChaCha8Rng, scenario: Scenario, photos: &[Arc<Photo>]) -> Texture {
    let seed = rng.random::<u32>();
    let pick = rng.random_range(0.0..1.0);
    match scenario {
        Scenario::LowTexture if pick < 0.85 => Texture::LowTexture {
            seed,
            colour: colour(rng, 0.35, 0.7),
            amplitude: rng.random_range(0.005..0.03),
        },
        Scenario::RepetitiveTexture if pick < 0.85 => {
            let (a, b) = (colour(rng, 0.05, 0.3), colour(rng, 0.7, 0.95));
            if rng.random_bool(0.5) {
                Texture::Checker {
                    period: rng.random_range(0.08..0.3),
                    a,
                    b,
                }
            } else {
                Texture::Stripes {
                    period: rng.random_range(0.05..0.25),
                    a,
                    b,
                }
            }
        }
        _ if !photos.is_empty() && pick < 0.5 => {
            let photo = photos[rng.random_range(0..photos.len())].clone();
            let offset = [
                rng.random_range(0.0..photo.width as f64),
                rng.random_range(0.0..photo.height as f64),
            ];
            Texture::Photo {
                photo,
                pixels_per_metre: rng.random_range(120.0..400.0),
                offset,
            }
        }
        _ => Texture::Noise {
            seed,
            frequency: rng.random_range(2.0..8.0),
            octaves: rng.random_range(3..6),
            dark: colour(rng, 0.0, 0.35),
            light: colour(rng, 0.6, 1.0),
        },
    }
}

const FLOOR_Y: f64 = 1.4;

/// Draws the scene of one sequence. `scenario = None` picks one at random.
pub fn draw_scene(
    seed: u64,
    scenario: Option<Scenario>,
    hfov_range_deg: (f64, f64),
    photos: &[Arc<Photo>],
) -> SceneSpec {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let scenario = scenario.unwrap_or_else(|| Scenario::ALL[rng.random_range(0..Scenario::ALL.len())]);
    let hfov_deg = rng.random_range(hfov_range_deg.0..=hfov_range_deg.1);
    let mut objects = Vec::new();
    let static_obj = |shape, texture| Object {
        shape,
        texture,
        velocity: Vector3::zeros(),
    };
    // The room: floor, back wall, side walls, ceiling (depths stay below 13 m, the 16-bit limit).
    let (half_w, back_z, ceil_y) = (
        rng.random_range(3.0..5.0),
        rng.random_range(7.0..11.0),
        rng.random_range(-2.4..-1.6),
    );
    let (x0, z0) = (-half_w, -3.0);
    let quads = [
        (
            Vector3::new(x0, FLOOR_Y, z0),
            Vector3::new(2.0 * half_w, 0.0, 0.0),
            Vector3::new(0.0, 0.0, back_z - z0),
        ),
        (
            Vector3::new(x0, ceil_y, back_z),
            Vector3::new(2.0 * half_w, 0.0, 0.0),
            Vector3::new(0.0, FLOOR_Y - ceil_y, 0.0),
        ),
        (
            Vector3::new(x0, ceil_y, z0),
            Vector3::new(0.0, 0.0, back_z - z0),
            Vector3::new(0.0, FLOOR_Y - ceil_y, 0.0),
        ),
        (
            Vector3::new(half_w, ceil_y, z0),
            Vector3::new(0.0, 0.0, back_z - z0),
            Vector3::new(0.0, FLOOR_Y - ceil_y, 0.0),
        ),
        (
            Vector3::new(x0, ceil_y, z0),
            Vector3::new(2.0 * half_w, 0.0, 0.0),
            Vector3::new(0.0, 0.0, back_z - z0),
        ),
    ];
    for (origin, axis_u, axis_v) in quads {
        let t = texture(&mut rng, scenario, photos);
        objects.push(static_obj(Shape::Quad { origin, axis_u, axis_v }, t));
    }
    for _ in 0..rng.random_range(2..6) {
        let half = Vector3::new(
            rng.random_range(0.2..0.8),
            rng.random_range(0.2..0.9),
            rng.random_range(0.2..0.8),
        );
        let centre = Vector3::new(
            rng.random_range(-2.5..2.5),
            FLOOR_Y - half.y,
            rng.random_range(2.5..back_z - 1.5),
        );
        let t = texture(&mut rng, scenario, photos);
        objects.push(static_obj(
            Shape::Cuboid {
                centre,
                half,
                yaw_rad: rng.random_range(0.0..1.5),
            },
            t,
        ));
    }
    for _ in 0..rng.random_range(1..4) {
        let radius = rng.random_range(0.2..0.7);
        let centre = Vector3::new(
            rng.random_range(-2.5..2.5),
            FLOOR_Y - radius - rng.random_range(0.0..0.8),
            rng.random_range(2.5..back_z - 1.0),
        );
        let t = texture(&mut rng, scenario, photos);
        objects.push(static_obj(Shape::Sphere { centre, radius }, t));
    }
    let sign = |rng: &mut ChaCha8Rng| if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let deg = |d: f64| d.to_radians();
    let general = |rng: &mut ChaCha8Rng| {
        let dir = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.5..1.0),
        )
        .normalize();
        let v = dir * rng.random_range(0.015..0.05);
        CameraPath {
            velocity_m: [v.x, v.y, v.z],
            rates_rad: [
                deg(rng.random_range(-1.2..1.2)),
                deg(rng.random_range(-0.5..0.5)),
                deg(rng.random_range(-0.3..0.3)),
            ],
            wobble_m: 0.02,
            wobble_rad: deg(1.0),
        }
    };
    let path = match scenario {
        Scenario::Forward => CameraPath {
            velocity_m: [0.0, 0.0, rng.random_range(0.02..0.05)],
            rates_rad: [0.0; 3],
            wobble_m: 0.003,
            wobble_rad: deg(0.2),
        },
        Scenario::Sideways => CameraPath {
            velocity_m: [sign(&mut rng) * rng.random_range(0.02..0.06), 0.0, 0.0],
            rates_rad: [0.0; 3],
            wobble_m: 0.0,
            wobble_rad: 0.0,
        },
        Scenario::PureRotation => CameraPath {
            velocity_m: [0.0; 3],
            rates_rad: [
                sign(&mut rng) * deg(rng.random_range(0.5..1.5)),
                deg(rng.random_range(-0.4..0.4)),
                0.0,
            ],
            wobble_m: 0.0,
            wobble_rad: deg(0.5),
        },
        Scenario::TinyBaseline => {
            let mut p = general(&mut rng);
            p.velocity_m = p.velocity_m.map(|v| v * 0.05);
            p.wobble_m = 0.0005;
            p
        }
        _ => general(&mut rng),
    };
    match scenario {
        Scenario::MovingObjects => {
            let statics = objects.len();
            for i in 0..rng.random_range(1..4usize) {
                let idx = 5 + i % (statics - 5);
                // Always some motion in depth, so the object's depth changes as well as its place.
                let vz = sign(&mut rng) * rng.random_range(0.02..0.05);
                objects[idx].velocity = Vector3::new(rng.random_range(-0.08..0.08), 0.0, vz);
            }
        }
        Scenario::LargeMovingObject => {
            let half = Vector3::new(rng.random_range(0.8..1.5), rng.random_range(0.8..1.4), 0.3);
            let z = rng.random_range(1.6..3.0);
            let s = sign(&mut rng);
            let t = texture(&mut rng, scenario, photos);
            objects.push(Object {
                shape: Shape::Cuboid {
                    centre: Vector3::new(-s * 1.5, FLOOR_Y - half.y, z),
                    half,
                    yaw_rad: 0.0,
                },
                texture: t,
                velocity: Vector3::new(s * rng.random_range(0.05..0.1), 0.0, rng.random_range(0.03..0.06)),
            });
        }
        _ => {}
    }
    let photometry = if scenario == Scenario::Photometric {
        Photometry {
            gain_amplitude: rng.random_range(0.2..0.45),
            gain_rate: rng.random_range(0.2..0.6),
            gain_phase: rng.random_range(0.0..std::f32::consts::TAU),
            noise_sigma: rng.random_range(0.01..0.04),
            blur_passes: rng.random_range(0..3),
        }
    } else {
        Photometry {
            noise_sigma: 0.004,
            ..Photometry::NONE
        }
    };
    SceneSpec {
        scenario,
        hfov_deg,
        objects,
        path,
        photometry,
        lens: Lens::PINHOLE,
        tilt: Tilt::LEVEL,
    }
}
