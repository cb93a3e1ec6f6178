//! Whose code runs SIFT, side by side on the same frames: depthmine's detector and descriptor
//! (the default), OpenCV's detector with depthmine's descriptor, and OpenCV's
//! `detectAndCompute`, with the miner's SIFT options (first octave 0), one thread, the fastest
//! of 7 alternating runs per frame; also OpenCV's `detect` alone. It reports how many of
//! depthmine's keypoints are OpenCV's to the bit and how far their descriptors are apart
//! (cosine of the RootSIFT vectors).
//!
//! `MALLOC_MMAP_THRESHOLD_=33554432 cargo run --release --workspace --features
//! depthmine-features/kornia --example sift_ab -- FRAME.png …` (the threshold is the one the
//! `depthmine` binary sets for itself).

use depthmine_features::{extract_features, set_backend_threads, Backend, GrayImage, SiftCode, SiftOptions};
use opencv::core::{no_array, KeyPoint, Mat, Vector};
use opencv::features2d::SIFT;
use opencv::prelude::*;
use std::time::Instant;

const RUNS: usize = 7;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    set_backend_threads(1);
    let images = std::env::args()
        .skip(1)
        .map(|a| GrayImage::read(std::path::Path::new(&a)))
        .collect::<Result<Vec<_>, _>>()?;
    if images.is_empty() {
        return Err("give one or more image files".into());
    }
    let base = SiftOptions {
        first_octave: 0,
        ..SiftOptions::default()
    };
    let codes = [SiftCode::Depthmine, SiftCode::OpenCvDetector, SiftCode::OpenCv];
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let mut sift = SIFT::create(
        0,
        base.octave_layers as i32,
        base.contrast_threshold,
        base.edge_threshold,
        base.sigma,
    )?;
    let mut ms = [0f64; 3];
    let mut ms_detect = 0.0;
    let (mut worst_cosine, mut same, mut ours_n, mut theirs_n) = (1f32, 0usize, 0usize, 0usize);
    for image in &images {
        // The miner's first octave 0: OpenCV's upsampling pipeline on the half-size frame.
        let half = image.half();
        let bytes = half.to_u8();
        let mat = Mat::new_rows_cols_with_data(half.height as i32, half.width as i32, &bytes)?;
        let mut best = [f64::MAX; 3];
        let mut best_detect = f64::MAX;
        let mut features = Vec::new();
        for run in 0..RUNS {
            for (k, code) in codes.iter().enumerate() {
                let options = SiftOptions {
                    sift_code: *code,
                    ..base
                };
                let t = Instant::now();
                let f = pool.install(|| extract_features(image, &options, Backend::OpenCv))?;
                best[k] = best[k].min(t.elapsed().as_secs_f64());
                if run == 0 {
                    features.push(f);
                }
            }
            let mut kp = Vector::<KeyPoint>::new();
            let t = Instant::now();
            sift.detect(&mat, &mut kp, &no_array())?;
            best_detect = best_detect.min(t.elapsed().as_secs_f64());
        }
        // Keypoints of the full path against OpenCV's, and descriptors where they coincide.
        let (ours, theirs) = (&features[0], &features[2]);
        ours_n += ours.len();
        theirs_n += theirs.len();
        let mut j = 0;
        for (i, kp) in ours.keypoints.iter().enumerate() {
            while j < theirs.len() && key(&theirs.keypoints[j]) < key(kp) {
                j += 1;
            }
            if j < theirs.len() && theirs.keypoints[j] == *kp {
                same += 1;
                let cosine: f32 = ours
                    .descriptor(i)
                    .iter()
                    .zip(theirs.descriptor(j))
                    .map(|(x, y)| x * y)
                    .sum();
                worst_cosine = worst_cosine.min(cosine);
            }
        }
        for k in 0..3 {
            ms[k] += best[k] * 1e3;
        }
        ms_detect += best_detect * 1e3;
    }
    let n = images.len() as f64;
    println!(
        "{} frames: ms per frame (fastest of {RUNS}) depthmine SIFT {:.1}, OpenCV detect + depthmine descriptors {:.1}, \
         OpenCV {:.1} (ratios {:.2}, {:.2}), OpenCV detect alone {:.1}; keypoints per frame {:.0} vs OpenCV's {:.0}, \
         {:.2} % identical, worst descriptor cosine of those {worst_cosine:.5}",
        images.len(),
        ms[0] / n,
        ms[1] / n,
        ms[2] / n,
        ms[0] / ms[2],
        ms[1] / ms[2],
        ms_detect / n,
        ours_n as f64 / n,
        theirs_n as f64 / n,
        100.0 * same as f64 / theirs_n.max(1) as f64,
    );
    Ok(())
}

/// The canonical order of `Features` (row, column, size, angle).
fn key(k: &depthmine_features::Keypoint) -> (i64, i64, i64, i64) {
    let q = |v: f32| (f64::from(v) * 1e6).round() as i64;
    (q(k.y), q(k.x), q(k.size), q(k.angle_rad))
}
