//! Ray casting one frame: colour, exact z-depth and the moving-object mask, through the
//! sequence's lens (distortion, rolling shutter; a global-shutter pinhole by default).

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::scenario::SceneSpec;
use crate::scene::FrameScene;

/// One rendered frame, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderedFrame {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Colour, row-major.
    pub rgb: Vec<[u8; 3]>,
    /// z in the camera frame, metres; 0 where nothing was hit.
    pub depth_m: Vec<f32>,
    /// Pixels showing an independently moving object.
    pub moving: Vec<bool>,
}

fn box_blur(img: &mut [[f32; 3]], w: usize, h: usize) {
    let src = img.to_vec();
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0f32; 3];
            let mut n = 0f32;
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                    if xx >= 0 && yy >= 0 && (xx as usize) < w && (yy as usize) < h {
                        let p = src[yy as usize * w + xx as usize];
                        for c in 0..3 {
                            acc[c] += p[c];
                        }
                        n += 1.0;
                    }
                }
            }
            img[y * w + x] = acc.map(|a| a / n);
        }
    }
}

/// Renders frame `k` of `spec` at `width`×`height`; `seed` drives the sensor noise.
pub fn render_frame(spec: &SceneSpec, k: usize, width: u32, height: u32, seed: u64) -> RenderedFrame {
    let (w, h) = (width as usize, height as usize);
    let focal = (f64::from(width) / 2.0) / (spec.hfov_deg.to_radians() / 2.0).tan();
    let (cx, cy) = ((f64::from(width) - 1.0) / 2.0, (f64::from(height) - 1.0) / 2.0);
    let lens = &spec.lens;
    let (rotation, centre) = spec.pose(k);
    let scene = FrameScene::new(&spec.objects, k as f64);
    let cam_from_world = rotation.inverse();
    let mut colour = vec![[0f32; 3]; w * h];
    let mut depth_m = vec![0f32; w * h];
    let mut moving = vec![false; w * h];
    colour
        .par_chunks_mut(w)
        .zip(depth_m.par_chunks_mut(w))
        .zip(moving.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, ((crow, drow), mrow))| {
            // Under a rolling shutter each row has its own pose and moving objects their own
            // place; depth stays z in the frame's camera (the middle row's), whose pose is written.
            let row = lens.is_rolling().then(|| {
                let t = lens.row_time(k, y, h);
                let (r, c) = spec.pose_at(t);
                (r, c, FrameScene::new(&spec.objects, t))
            });
            let (row_rotation, row_centre, row_scene) = match &row {
                Some((r, c, s)) => (r, c, s),
                None => (&rotation, &centre, &scene),
            };
            for x in 0..w {
                // z = 1 in the camera frame, so the ray parameter of a hit is its depth.
                let (rx, ry) = lens.ray((x as f64 - cx) / focal, (y as f64 - cy) / focal);
                let dir = row_rotation * Vector3::new(rx, ry, 1.0);
                if let Some(hit) = row_scene.cast(row_centre, &dir) {
                    let object = row_scene.object(hit.object);
                    crow[x] = object.texture.sample(hit.u, hit.v);
                    drow[x] = if row.is_some() {
                        (cam_from_world * (row_centre + dir * hit.t - centre)).z as f32
                    } else {
                        hit.t as f32
                    };
                    mrow[x] = object.is_moving();
                }
            }
        });
    let p = &spec.photometry;
    let gain = 1.0 + p.gain_amplitude * (k as f32 * p.gain_rate + p.gain_phase).sin();
    for _ in 0..p.blur_passes {
        box_blur(&mut colour, w, h);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(depthmine_dataset::seed::indexed(seed, k as u64));
    let rgb = colour
        .iter()
        .map(|c| {
            c.map(|v| {
                let noise = if p.noise_sigma > 0.0 {
                    // Sum of 4 uniforms: close enough to Gaussian for sensor noise, and cheap.
                    let s: f32 = (0..4).map(|_| rng.random_range(-1.0f32..1.0)).sum();
                    s * p.noise_sigma * (3.0f32 / 4.0).sqrt()
                } else {
                    0.0
                };
                ((v * gain + noise).clamp(0.0, 1.0) * 255.0).round() as u8
            })
        })
        .collect();
    RenderedFrame {
        width,
        height,
        rgb,
        depth_m,
        moving,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lens::Lens;
    use crate::scenario::{draw_scene, CameraPath, Photometry, Scenario};
    use crate::scene::{Object, Shape};
    use crate::texture::Texture;

    const WALL_Z: f64 = 10.0;

    /// A fronto-parallel wall at z = 10 m and `object` in front of it, seen by a camera on `path`
    /// through `lens`, 90° HFOV (focal = half the width).
    fn spec(object: Shape, path: CameraPath, lens: Lens) -> SceneSpec {
        let texture = Texture::Checker {
            period: 0.5,
            a: [0.2; 3],
            b: [0.8; 3],
        };
        let wall = Shape::Quad {
            origin: Vector3::new(-50.0, -50.0, WALL_Z),
            axis_u: Vector3::new(100.0, 0.0, 0.0),
            axis_v: Vector3::new(0.0, 100.0, 0.0),
        };
        let mut spec = draw_scene(0, Some(Scenario::General), (90.0, 90.0), &[]);
        spec.objects = [wall, object]
            .into_iter()
            .map(|shape| Object {
                shape,
                texture: texture.clone(),
                velocity: Vector3::zeros(),
            })
            .collect();
        spec.path = path;
        spec.photometry = Photometry::NONE;
        spec.lens = lens;
        spec
    }

    fn still() -> CameraPath {
        CameraPath {
            velocity_m: [0.0; 3],
            rates_rad: [0.0; 3],
            wobble_m: 0.0,
            wobble_rad: 0.0,
        }
    }

    /// Pixels over 2 m nearer than the wall: (mean column, mean row, count) over rows `rows`.
    fn object_centroid(f: &RenderedFrame, rows: std::ops::Range<usize>) -> (f64, f64, usize) {
        let w = f.width as usize;
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
        for y in rows {
            for x in 0..w {
                let z = f64::from(f.depth_m[y * w + x]);
                if z > 0.0 && z < WALL_Z - 2.0 {
                    sx += x as f64;
                    sy += y as f64;
                    n += 1;
                }
            }
        }
        (sx / n as f64, sy / n as f64, n)
    }

    #[test]
    fn distortion_moves_a_point_to_where_the_lens_model_puts_it() {
        // A small sphere at normalised (0.5, 0.3): the pinhole images it at c + f·(0.5, 0.3);
        // barrel k1 = 0.2 pulls it to the m with m·(1 + 0.2·|m|²) = (0.5, 0.3).
        let (w, h, f) = (320usize, 240usize, 160.0);
        let (cx, cy) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
        let sphere = Shape::Sphere {
            centre: Vector3::new(0.5 * 5.0, 0.3 * 5.0, 5.0),
            radius: 0.2,
        };
        let k1 = 0.2;
        let mut m = (0.5f64, 0.3f64);
        for _ in 0..50 {
            let s = 1.0 + k1 * (m.0 * m.0 + m.1 * m.1);
            m = (0.5 / s, 0.3 / s);
        }
        for (lens, expect) in [
            (Lens::PINHOLE, (cx + f * 0.5, cy + f * 0.3)),
            (
                Lens {
                    k1,
                    readout_frames: 0.0,
                },
                (cx + f * m.0, cy + f * m.1),
            ),
        ] {
            let frame = render_frame(&spec(sphere.clone(), still(), lens), 0, w as u32, h as u32, 0);
            let (x, y, n) = object_centroid(&frame, 0..h);
            assert!(n > 20, "the sphere is seen ({n} px)");
            assert!(
                (x - expect.0).abs() < 0.5 && (y - expect.1).abs() < 0.5,
                "{lens:?}: ({x}, {y}) vs {expect:?}"
            );
        }
        assert!(
            f * (0.5 - m.0).hypot(0.3 - m.1) > 4.0,
            "the test separates the two models"
        );
    }

    #[test]
    fn a_rolling_shutter_shears_a_pole_and_depth_stays_in_the_frames_camera() {
        // The camera moves right 0.1 m per frame and forward 0.2 m; a vertical pole 5 m ahead of
        // its start. Read over 0.8 frames, the bottom rows are exposed 0.8 frames after the top
        // ones, when the camera is 0.08 m further right, so the pole sits ~3 px further left there.
        let (w, h, f) = (320usize, 240usize, 160.0);
        let pole = Shape::Cuboid {
            centre: Vector3::new(0.0, 0.0, 5.0),
            half: Vector3::new(0.05, 20.0, 0.05),
            yaw_rad: 0.0,
        };
        let path = CameraPath {
            velocity_m: [0.1, 0.0, 0.2],
            ..still()
        };
        let k = 3;
        let shear = |lens: Lens| {
            let frame = render_frame(&spec(pole.clone(), path, lens), k, w as u32, h as u32, 0);
            let top = object_centroid(&frame, 0..20).0;
            let bottom = object_centroid(&frame, h - 20..h).0;
            (bottom - top, frame)
        };
        let (global, frame) = shear(Lens::PINHOLE);
        assert!(
            global.abs() < 0.05,
            "a global shutter keeps the pole upright ({global} px)"
        );
        // A pinhole frame's wall depth is its distance from the frame's camera.
        let wall = f64::from(frame.depth_m[5 * w + 5]);
        assert!((wall - (WALL_Z - 0.2 * k as f64)).abs() < 1e-3);
        let readout = 0.8;
        // Rows 0–19 and h−20..h are exposed around rows 9.5 and h − 10.5: where the pole sits
        // for the camera at those times.
        let lens = Lens {
            k1: 0.0,
            readout_frames: readout,
        };
        let column = |row: f64| {
            let t = k as f64 + readout * (row / (h - 1) as f64 - 0.5);
            -f * 0.1 * t / (5.0 - 0.2 * t)
        };
        let expected = column(h as f64 - 10.5) - column(9.5);
        let (rolled, frame) = shear(lens);
        assert!(expected < -2.0 && (lens.row_time(k, h - 1, h) - lens.row_time(k, 0, h) - readout).abs() < 1e-12);
        assert!(
            (rolled - expected).abs() < 0.1 * expected.abs(),
            "shear {rolled} px, expected {expected}"
        );
        // Depth is z in the frame's (middle row's) camera, not the row's: the wall at 10 m is
        // 10 − 0.2·k from it in every row, though the top row's camera was 0.08 m further back.
        for y in [0, h / 2, h - 1] {
            let z = f64::from(frame.depth_m[y * w + 5]);
            assert!((z - (WALL_Z - 0.2 * k as f64)).abs() < 1e-3, "row {y}: {z}");
        }
    }
}
