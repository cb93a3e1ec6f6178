//! Feature extraction and matching timings of depthmine's backends, one JSON line per input.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use depthmine_features::{
    extract_features, match_features, set_backend_threads, Backend, GrayImage, MatchOptions, SiftOptions,
};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    set_backend_threads(threads);
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("thread pool")
}

/// Median SIFT time per image (decoding excluded) with `threads` threads.
pub fn time_extraction(backend: &str, threads: usize, reps: usize, images: &[String]) -> Result<()> {
    let backend = match backend {
        "opencv" => Backend::OpenCv,
        "kornia" => Backend::Kornia,
        other => bail!("unknown backend {other}"),
    };
    let pool = pool(threads)?;
    let options = SiftOptions::default();
    for path in images {
        let img = GrayImage::read(Path::new(path))?;
        let (times, n) = pool.install(|| -> Result<(Vec<f64>, usize)> {
            let mut times = Vec::with_capacity(reps);
            let mut n = 0;
            for _ in 0..reps.max(1) {
                let t = Instant::now();
                n = extract_features(&img, &options, backend)?.len();
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            Ok((times, n))
        })?;
        println!(
            "{}",
            serde_json::json!({"image": path, "backend": backend.name(), "threads": threads, "width": img.width,
                "height": img.height, "keypoints": n, "median_ms": median(times)})
        );
    }
    Ok(())
}

/// Median matching time of one pair (features extracted once, OpenCV SIFT).
pub fn time_matching(threads: usize, reps: usize, a: &PathBuf, b: &PathBuf) -> Result<()> {
    let pool = pool(threads)?;
    let backend = Backend::default_available().context("no SIFT backend")?;
    let fa = extract_features(&GrayImage::read(a)?, &SiftOptions::default(), backend)?;
    let fb = extract_features(&GrayImage::read(b)?, &SiftOptions::default(), backend)?;
    let options = MatchOptions::default();
    let (times, n) = pool.install(|| -> Result<(Vec<f64>, usize)> {
        let mut times = Vec::with_capacity(reps);
        let mut n = 0;
        for _ in 0..reps.max(1) {
            let t = Instant::now();
            n = match_features(&fa, &fb, &options)?.len();
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        Ok((times, n))
    })?;
    println!(
        "{}",
        serde_json::json!({"pair": [a, b], "threads": threads, "keypoints": [fa.len(), fb.len()], "matches": n, "median_ms": median(times)})
    );
    Ok(())
}
