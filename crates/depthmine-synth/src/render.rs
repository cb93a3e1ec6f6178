//! Ray casting one frame: colour, exact z-depth and the moving-object mask.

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
    let (rotation, centre) = spec.path.pose(k);
    let scene = FrameScene::new(&spec.objects, k);
    let mut colour = vec![[0f32; 3]; w * h];
    let mut depth_m = vec![0f32; w * h];
    let mut moving = vec![false; w * h];
    colour
        .par_chunks_mut(w)
        .zip(depth_m.par_chunks_mut(w))
        .zip(moving.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, ((crow, drow), mrow))| {
            for x in 0..w {
                // z = 1 in the camera frame, so the ray parameter of a hit is its depth.
                let dir = rotation * Vector3::new((x as f64 - cx) / focal, (y as f64 - cy) / focal, 1.0);
                if let Some(hit) = scene.cast(&centre, &dir) {
                    let object = scene.object(hit.object);
                    crow[x] = object.texture.sample(hit.u, hit.v);
                    drow[x] = hit.t as f32;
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
