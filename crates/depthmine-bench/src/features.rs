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

/// The backend a command line names.
fn backend_named(name: &str) -> Result<Backend> {
    Ok(match name {
        "opencv" => Backend::OpenCv,
        "kornia" => Backend::Kornia,
        other => bail!("unknown backend {other}"),
    })
}

/// Median SIFT time per image (decoding excluded) with `threads` threads.
pub fn time_extraction(backend: &str, threads: usize, reps: usize, images: &[String]) -> Result<()> {
    let backend = backend_named(backend)?;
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

/// SHA-256 of each image's keypoints, descriptors and self-match dot products (the bytes the
/// miner's output depends on), to compare CPU dispatch levels and thread counts
/// (`OPENCV_CPU_DISABLE=AVX512_SKX,AVX2,FMA3,AVX depthmine-bench feature-hashes opencv 1 …`).
pub fn hashes(backend: &str, threads: usize, images: &[String]) -> Result<()> {
    let backend = backend_named(backend)?;
    let pool = pool(threads)?;
    for path in images {
        let img = GrayImage::read(Path::new(path))?;
        let f = pool.install(|| extract_features(&img, &SiftOptions::default(), backend))?;
        let mut kp = Vec::new();
        for k in &f.keypoints {
            for v in [k.x, k.y, k.size, k.angle_rad, k.response] {
                kp.extend_from_slice(&v.to_le_bytes());
            }
        }
        let desc: Vec<u8> = f.descriptors.iter().flat_map(|v| v.to_le_bytes()).collect();
        let matches = pool.install(|| match_features(&f, &f, &MatchOptions::default()))?;
        let m: Vec<u8> = matches
            .iter()
            .flat_map(|m| [m.index1 as f32, m.index2 as f32, m.distance])
            .flat_map(f32::to_le_bytes)
            .collect();
        println!(
            "{}",
            serde_json::json!({"image": path, "keypoints": f.len(), "keypoints_sha256": depthmine_dataset::sha256_hex(&kp),
                "descriptors_sha256": depthmine_dataset::sha256_hex(&desc), "self_matches_sha256": depthmine_dataset::sha256_hex(&m)})
        );
    }
    Ok(())
}
