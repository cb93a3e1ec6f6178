//! Who describes OpenCV's keypoints, side by side on the same frames: depthmine's descriptor
//! kernel against OpenCV's `detectAndCompute`, with the miner's SIFT options (first octave 0),
//! one thread, the fastest of 7 alternating runs per frame; also OpenCV's `detect` alone, the
//! part both share. The two must give the same keypoints; it reports how far their
//! descriptors are apart (cosine of the RootSIFT vectors).
//!
//! `cargo run --release --workspace --features depthmine-features/kornia --example descriptor_ab -- FRAME.png …`

use depthmine_features::{extract_features, set_backend_threads, Backend, DescriptorCode, GrayImage, SiftOptions};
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
    let ours = SiftOptions {
        descriptor_code: DescriptorCode::Depthmine,
        ..base
    };
    let theirs = SiftOptions {
        descriptor_code: DescriptorCode::OpenCv,
        ..base
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let mut sift = SIFT::create(
        0,
        base.octave_layers as i32,
        base.contrast_threshold,
        base.edge_threshold,
        base.sigma,
    )?;
    let (mut ms_ours, mut ms_theirs, mut ms_detect) = (0.0, 0.0, 0.0);
    let (mut worst_cosine, mut keypoints) = (1f32, 0usize);
    for image in &images {
        // The miner's first octave 0: OpenCV's upsampling pipeline on the half-size frame.
        let half = image.half();
        let bytes = half.to_u8();
        let mat = Mat::new_rows_cols_with_data(half.height as i32, half.width as i32, &bytes)?;
        let (mut best_ours, mut best_theirs, mut best_detect) = (f64::MAX, f64::MAX, f64::MAX);
        for _ in 0..RUNS {
            let t = Instant::now();
            let a = pool.install(|| extract_features(image, &ours, Backend::OpenCv))?;
            best_ours = best_ours.min(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let b = pool.install(|| extract_features(image, &theirs, Backend::OpenCv))?;
            best_theirs = best_theirs.min(t.elapsed().as_secs_f64());
            let mut kp = Vector::<KeyPoint>::new();
            let t = Instant::now();
            sift.detect(&mat, &mut kp, &no_array())?;
            best_detect = best_detect.min(t.elapsed().as_secs_f64());
            if a.keypoints != b.keypoints {
                return Err("the two paths gave different keypoints".into());
            }
            keypoints += a.len();
            for i in 0..a.len() {
                let cosine: f32 = a.descriptor(i).iter().zip(b.descriptor(i)).map(|(x, y)| x * y).sum();
                worst_cosine = worst_cosine.min(cosine);
            }
        }
        ms_ours += best_ours * 1e3;
        ms_theirs += best_theirs * 1e3;
        ms_detect += best_detect * 1e3;
    }
    let n = images.len() as f64;
    println!(
        "{} frames, {:.0} keypoints each: ms per frame (fastest of {RUNS}) depthmine descriptors {:.1}, OpenCV's {:.1} \
         (ratio {:.2}), OpenCV detect alone {:.1}; worst descriptor cosine {worst_cosine:.5}",
        images.len(),
        keypoints as f64 / (n * RUNS as f64),
        ms_ours / n,
        ms_theirs / n,
        ms_ours / ms_theirs,
        ms_detect / n,
    );
    Ok(())
}
