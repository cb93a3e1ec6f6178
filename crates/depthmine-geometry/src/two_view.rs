//! The two-view reconstruction pipeline (docs/architecture.md §4): the one code path
//! used for mining and for QANet training.
//!
//! ```text
//! matches ─► F (LO-RANSAC, zero-outlier policy) ─► focal search (grid + golden section)
//!         ─► pose (cheirality) ─► (f, R, t) refined on the matches near F ─► triangulation ─► Reconstruction
//! ```

use std::time::Instant;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

pub use crate::error::{InputError, Rejection, TwoViewError};
use crate::focal_search::{
    count_in_front, observability_of, point_error_px, search_focal, CentredMatches, FocalObservability, FocalSample,
    FocalSearchOptions,
};
use crate::fundamental::{estimate_fundamental, sampson_distance, FundamentalOptions};
use crate::pose_refinement::{refine_pose, PoseRefinementOptions};
use crate::triangulation::triangulate_normalized;
use crate::types::{ImageSize, Match, RigidTransform};

/// Options of [`reconstruct_two_view`]; every field has a documented default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwoViewOptions {
    /// The fundamental-matrix stage.
    pub fundamental: FundamentalOptions,
    /// The focal-length search and triangulation.
    pub focal: FocalSearchOptions,
    /// Fewest points in front of both cameras for a reconstruction to be returned. Default 8.
    pub min_points_in_front: usize,
    /// The (f, R, t) refinement after the focal search (default on; absent in old files = default).
    #[serde(default)]
    pub refinement: PoseRefinementOptions,
}

impl Default for TwoViewOptions {
    fn default() -> Self {
        Self {
            fundamental: FundamentalOptions::default(),
            focal: FocalSearchOptions::default(),
            min_points_in_front: 8,
            refinement: PoseRefinementOptions::default(),
        }
    }
}

impl TwoViewOptions {
    /// The defaults without the (f, R, t) refinement: focal and pose from the focal search
    /// alone, as the paper does (mining's and QANet training sets' default).
    pub fn search_only() -> Self {
        let mut o = Self::default();
        o.refinement.enabled = false;
        o
    }

    /// Sets every seed of the pipeline (only RANSAC samples at random).
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.fundamental.ransac.seed = seed;
        self
    }
}

/// One reconstructed point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReconstructedPoint {
    /// Index of the match in the input.
    pub match_index: usize,
    /// The point in camera-1 coordinates (units of the baseline).
    pub point_in_cam1: Vector3<f64>,
    /// Depth (z) in camera 1 and camera 2, in units of the baseline (‖t‖ = 1). Non-positive or NaN when behind.
    pub depth_in_cam1: f64,
    /// See `depth_in_cam1`.
    pub depth_in_cam2: f64,
    /// Sampson distance under the final F, px.
    pub sampson_px: f64,
    /// Triangulation angle, radians.
    pub tri_angle_rad: f64,
    /// Mean of the two views' reprojection errors, px (the penalty if behind a camera).
    pub reproj_error_px: f64,
    /// Whether the point lies in front of both cameras.
    pub in_front: bool,
}

pub use depthmine_dataset::TwoViewTimings;

/// A two-view reconstruction.
#[derive(Debug, Clone, PartialEq)]
pub struct Reconstruction {
    /// The image size.
    pub image_size: ImageSize,
    /// The estimated focal length, pixels.
    pub focal_px: f64,
    /// Whether `focal_px` and `cam2_from_cam1` come from the refinement (else from the search alone).
    pub refined: bool,
    /// The score curve of the grid search, `(f, error)` per grid value.
    pub focal_curve: Vec<FocalSample>,
    /// Whether the curve pins the focal length, and the measures behind it.
    pub focal_observability: FocalObservability,
    /// ‖translation‖ = 1.
    pub cam2_from_cam1: RigidTransform,
    /// `x2ᵀ F x1 = 0`, pixel coordinates, unit Frobenius norm.
    pub fundamental: Matrix3<f64>,
    /// Indices of the matches used, ascending (the outlier-free subset).
    pub inliers: Vec<usize>,
    /// One per inlier, in the order of `inliers`.
    pub points: Vec<ReconstructedPoint>,
    /// Mean reprojection error over both views, pixels.
    pub mean_reproj_error_px: f64,
    /// Points in front of both cameras.
    pub num_in_front: usize,
    /// RANSAC trials run for F.
    pub ransac_trials: usize,
    /// Milliseconds per stage.
    pub timings: TwoViewTimings,
}

impl Reconstruction {
    /// Median triangulation angle of the points in front, radians (0 if none).
    pub fn median_tri_angle_rad(&self) -> f64 {
        median_tri_angle_rad(&self.points)
    }
}

fn median_tri_angle_rad(points: &[ReconstructedPoint]) -> f64 {
    let mut a: Vec<f64> = points.iter().filter(|p| p.in_front).map(|p| p.tri_angle_rad).collect();
    if a.is_empty() {
        return 0.0;
    }
    a.sort_by(f64::total_cmp);
    a[a.len() / 2]
}

/// Checks the image size, the coordinates (finite, inside the image up to half a pixel) and the options.
pub fn validate_input(matches: &[Match], size: ImageSize, options: &TwoViewOptions) -> Result<(), InputError> {
    if size.width == 0 || size.height == 0 {
        return Err(InputError::EmptyImage {
            width: size.width,
            height: size.height,
        });
    }
    options.focal.validate().map_err(InputError::InvalidOptions)?;
    options.refinement.validate().map_err(InputError::InvalidOptions)?;
    options.fundamental.ransac.validate().map_err(|e| match e {
        crate::ransac::RansacError::InvalidOptions(w) => InputError::InvalidOptions(w),
        _ => InputError::InvalidOptions("RANSAC options"),
    })?;
    for (index, m) in matches.iter().enumerate() {
        if !m.is_finite() {
            return Err(InputError::NonFinite { index });
        }
        for (image, p) in [(1u8, &m.point_in_image1), (2u8, &m.point_in_image2)] {
            if crate::matches_file::far_outside_image(p.x, p.y, size.width, size.height) {
                return Err(InputError::OutsideImage {
                    index,
                    image,
                    x: p.x,
                    y: p.y,
                    width: size.width,
                    height: size.height,
                });
            }
        }
    }
    Ok(())
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Reconstructs two views from their matches.
///
/// The result does not depend on the order of `matches`: they are put into a canonical
/// (lexicographic) order before anything random happens, and indices are mapped back.
pub fn reconstruct_two_view(
    matches: &[Match],
    size: ImageSize,
    options: &TwoViewOptions,
) -> Result<Reconstruction, TwoViewError> {
    let start = Instant::now();
    validate_input(matches, size, options)?;
    // Sort by the coordinates' bit patterns mapped to a total order (finite values checked above).
    let ordered = |v: f64| {
        let bits = v.to_bits();
        if bits >> 63 == 1 {
            !bits
        } else {
            bits | (1 << 63)
        }
    };
    let mut keyed: Vec<([u64; 4], usize)> = matches
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let k = [
                m.point_in_image1.x,
                m.point_in_image1.y,
                m.point_in_image2.x,
                m.point_in_image2.y,
            ]
            .map(ordered);
            (k, i)
        })
        .collect();
    keyed.sort_unstable();
    let order: Vec<usize> = keyed.into_iter().map(|(_, i)| i).collect();
    let sorted: Vec<Match> = order.iter().map(|&i| matches[i]).collect();
    let mut recon = reconstruct_canonical(&sorted, size, options, start)?;
    // Back to the caller's indices, inliers ascending.
    for p in &mut recon.points {
        p.match_index = order[p.match_index];
    }
    // Sort a permutation, not the (large) points themselves; match indices are unique.
    let mut perm: Vec<usize> = (0..recon.points.len()).collect();
    perm.sort_unstable_by_key(|&k| recon.points[k].match_index);
    recon.points = perm.iter().map(|&k| recon.points[k]).collect();
    recon.inliers = recon.points.iter().map(|p| p.match_index).collect();
    Ok(recon)
}

fn reconstruct_canonical(
    matches: &[Match],
    size: ImageSize,
    options: &TwoViewOptions,
    start: Instant,
) -> Result<Reconstruction, TwoViewError> {
    let fundamental = estimate_fundamental(matches, &options.fundamental)?;
    let fundamental_ms = ms_since(start);
    let mut recon =
        reconstruct_from_fundamental(matches, size, &fundamental.fundamental, fundamental.inliers, options)?;
    recon.ransac_trials = fundamental.ransac_trials;
    recon.timings.fundamental_ms = fundamental_ms;
    recon.timings.total_ms = ms_since(start);
    Ok(recon)
}

/// The part of the pipeline after F: focal search, pose, triangulation and cues, on the
/// matches `inliers` under a given `fundamental` (e.g. one from another estimator).
pub fn reconstruct_from_fundamental(
    matches: &[Match],
    size: ImageSize,
    fundamental: &Matrix3<f64>,
    inliers: Vec<usize>,
    options: &TwoViewOptions,
) -> Result<Reconstruction, TwoViewError> {
    let start = Instant::now();
    if inliers.iter().any(|&i| i >= matches.len()) {
        return Err(InputError::InvalidOptions("inlier index out of range").into());
    }
    let t_focal = Instant::now();
    let pts = CentredMatches::new(matches, &inliers, size);
    let search = search_focal(fundamental, size, &pts, &options.focal).ok_or(Rejection::FocalSearchFailed)?;
    let grid = options.focal.grid(size);
    let refinement = if options.refinement.enabled {
        // The refinement's matches: every match within the band of F (0: the inliers, `pts`).
        let band_px = options.refinement.band_px;
        let band_storage;
        let band = if band_px > 0.0 {
            let indices: Vec<usize> = (0..matches.len())
                .filter(|&i| {
                    sampson_distance(fundamental, &matches[i].point_in_image1, &matches[i].point_in_image2) <= band_px
                })
                .collect();
            band_storage = CentredMatches::new(matches, &indices, size);
            &band_storage
        } else {
            &pts
        };
        refine_pose(
            band,
            search.best.focal_px,
            &search.best.cam2_from_cam1,
            grid[0],
            grid[grid.len() - 1],
            &options.refinement,
        )
        // Where t is barely constrained (pure rotation, tiny baselines) the Sampson cost can
        // carry t anywhere, even through the cameras: a refinement that puts fewer points in
        // front than the search's pose is not taken.
        .filter(|r| {
            count_in_front(&pts, r.focal_px, &r.cam2_from_cam1)
                >= count_in_front(&pts, search.best.focal_px, &search.best.cam2_from_cam1)
        })
    } else {
        None
    };
    let refined = refinement.is_some();
    let (focal_px, pose, essential) = match refinement {
        Some(r) => (r.focal_px, r.cam2_from_cam1, r.essential),
        None => (search.best.focal_px, search.best.cam2_from_cam1, search.best.essential),
    };
    let focal_search_ms = ms_since(t_focal);

    let t_tri = Instant::now();
    let inv_f = 1.0 / focal_px;
    let mut points = Vec::with_capacity(inliers.len());
    let mut error_sum = 0.0;
    for (k, &index) in inliers.iter().enumerate() {
        let m = &matches[index];
        let (n1, n2) = pts.normalized(k, inv_f);
        let tri = triangulate_normalized(&n1, &n2, &pose, &essential, options.focal.corrections, true);
        let reproj_error_px = point_error_px(&tri, focal_px, &options.focal);
        error_sum += reproj_error_px;
        let sampson_px = sampson_distance(fundamental, &m.point_in_image1, &m.point_in_image2);
        points.push(ReconstructedPoint {
            match_index: index,
            point_in_cam1: tri.point_in_cam1,
            depth_in_cam1: tri.depth_in_cam1,
            depth_in_cam2: tri.depth_in_cam2,
            sampson_px,
            tri_angle_rad: tri.tri_angle_rad,
            reproj_error_px,
            in_front: tri.in_front,
        });
    }
    let num_in_front = points.iter().filter(|p| p.in_front).count();
    if num_in_front < options.min_points_in_front {
        return Err(Rejection::PointsBehindCameras {
            found: num_in_front,
            required: options.min_points_in_front,
        }
        .into());
    }
    let mean_reproj_error_px = error_sum / points.len().max(1) as f64;
    let triangulation_ms = ms_since(t_tri);
    let focal_observability = observability_of(&search.curve, median_tri_angle_rad(&points), &options.focal);
    Ok(Reconstruction {
        image_size: size,
        focal_px,
        refined,
        focal_curve: search.curve,
        focal_observability,
        cam2_from_cam1: pose,
        fundamental: *fundamental,
        inliers,
        points,
        mean_reproj_error_px,
        num_in_front,
        ransac_trials: 0,
        timings: TwoViewTimings {
            fundamental_ms: 0.0,
            focal_search_ms,
            triangulation_ms,
            total_ms: ms_since(start),
        },
    })
}
