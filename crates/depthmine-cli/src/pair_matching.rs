//! Images in, matches out: the glue `match` and `reconstruct` share.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use depthmine_features::{extract_features, match_features, Backend, GrayImage, MatchOptions, SiftOptions};
use depthmine_geometry::{ImageSize, Match};

use crate::exit::CliError;

/// Matches of an image pair, with what a report needs.
pub struct PairMatches {
    pub size: ImageSize,
    pub matches: Vec<Match>,
    pub num_keypoints: [usize; 2],
    pub features_ms: f64,
    pub matching_ms: f64,
}

/// Reads both images (bad files are bad input), extracts features and matches them.
pub fn match_pair(
    path1: &Path,
    path2: &Path,
    sift: &SiftOptions,
    matching: &MatchOptions,
    backend: Backend,
) -> Result<PairMatches> {
    let read = |p: &Path| GrayImage::read(p).map_err(|e| CliError::bad_input(e.into()));
    let (img1, img2) = (read(path1)?, read(path2)?);
    if (img1.width, img1.height) != (img2.width, img2.height) {
        return Err(CliError::bad_input(anyhow::anyhow!(
            "{} is {}×{} but {} is {}×{}: the frames of a pair must have the same size",
            path1.display(),
            img1.width,
            img1.height,
            path2.display(),
            img2.width,
            img2.height
        ))
        .into());
    }
    let t = Instant::now();
    let f1 = extract_features(&img1, sift, backend)?;
    let f2 = extract_features(&img2, sift, backend)?;
    let features_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let found = match_features(&f1, &f2, matching)?;
    let matching_ms = t.elapsed().as_secs_f64() * 1e3;
    let matches = depthmine_pipeline::matches_between(&f1, &f2, &found);
    if img1.contrast() < 1e-3 {
        tracing::warn!("{}: the image has almost no texture", path1.display());
    }
    Ok(PairMatches {
        size: ImageSize::new(img1.width, img1.height),
        matches,
        num_keypoints: [f1.len(), f2.len()],
        features_ms,
        matching_ms,
    })
}
