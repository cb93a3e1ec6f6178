//! The JSON document of one two-view result (what `depthmine two-view --json` prints and the
//! Python package parses), and its human summary: plain arrays, angles in degrees.

use serde::Serialize;

use crate::{Reconstruction, Rejection, TwoViewTimings};

/// One reconstructed point.
#[derive(Debug, Serialize)]
pub struct PointReport {
    /// Index into the input matches.
    #[serde(rename = "match")]
    pub match_index: usize,
    /// Position in camera 1's frame, units of the baseline.
    pub xyz_cam1: [f64; 3],
    /// Depth in camera 1.
    pub depth1: f64,
    /// Depth in camera 2.
    pub depth2: f64,
    /// Sampson distance under the final F, px.
    pub sampson_px: f64,
    /// Triangulation angle, degrees.
    pub tri_angle_deg: f64,
    /// Mean reprojection error of the two views, px.
    pub reproj_error_px: f64,
    /// In front of both cameras.
    pub in_front: bool,
}

/// `cam2_from_cam1`, rows of R and t.
#[derive(Debug, Serialize)]
pub struct PoseReport {
    /// Rotation, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Translation, unit length.
    pub translation: [f64; 3],
}

/// The focal curve's observability measures (see `FocalObservability`).
#[derive(Debug, Serialize)]
pub struct ObservabilityReport {
    /// Contrast of the curve's minimum.
    pub contrast: f64,
    /// Width of the minimum's basin, octaves of focal length.
    pub width_octaves: f64,
    /// Median parallax, degrees.
    pub parallax_deg: f64,
}

/// A two-view result: a reconstruction (`status: "ok"`) or the rejection's reason.
#[derive(Debug, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
#[allow(clippy::large_enum_variant)] // built once per run, printed, dropped
pub enum TwoViewReport {
    /// Reconstructed; the fields mirror [`Reconstruction`].
    #[allow(missing_docs)]
    Ok {
        width: u32,
        height: u32,
        num_matches: usize,
        focal_px: f64,
        /// Whether focal and pose were refined (on the matches near F) after the search.
        focal_refined: bool,
        hfov_deg: f64,
        focal_observable: bool,
        focal_observability: ObservabilityReport,
        focal_curve: Vec<[f64; 2]>,
        cam2_from_cam1: PoseReport,
        fundamental: [[f64; 3]; 3],
        inliers: Vec<usize>,
        num_in_front: usize,
        mean_reproj_error_px: f64,
        ransac_trials: usize,
        points: Vec<PointReport>,
        timings_ms: TwoViewTimings,
    },
    /// Rejected.
    Rejected {
        /// Matches given.
        num_matches: usize,
        /// Why, for a person.
        reason: String,
        /// Why, as a stable code (`Rejection::code`).
        reason_code: String,
    },
}

fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

impl TwoViewReport {
    /// The report of a reconstruction from `num_matches` matches.
    pub fn from_reconstruction(r: &Reconstruction, num_matches: usize) -> Self {
        let t = r.cam2_from_cam1.translation;
        TwoViewReport::Ok {
            width: r.image_size.width,
            height: r.image_size.height,
            num_matches,
            focal_px: r.focal_px,
            focal_refined: r.refined,
            hfov_deg: r.image_size.hfov_rad_for_focal(r.focal_px).to_degrees(),
            focal_observable: r.focal_observability.observable,
            focal_observability: ObservabilityReport {
                contrast: r.focal_observability.contrast,
                width_octaves: r.focal_observability.width_octaves,
                parallax_deg: r.focal_observability.parallax_deg,
            },
            focal_curve: r
                .focal_curve
                .iter()
                .map(|s| [s.focal_px, s.mean_reproj_error_px])
                .collect(),
            cam2_from_cam1: PoseReport {
                rotation: rows(&r.cam2_from_cam1.rotation),
                translation: [t.x, t.y, t.z],
            },
            fundamental: rows(&r.fundamental),
            inliers: r.inliers.clone(),
            num_in_front: r.num_in_front,
            mean_reproj_error_px: r.mean_reproj_error_px,
            ransac_trials: r.ransac_trials,
            points: r
                .points
                .iter()
                .map(|p| PointReport {
                    match_index: p.match_index,
                    xyz_cam1: [p.point_in_cam1.x, p.point_in_cam1.y, p.point_in_cam1.z],
                    depth1: p.depth_in_cam1,
                    depth2: p.depth_in_cam2,
                    sampson_px: p.sampson_px,
                    tri_angle_deg: p.tri_angle_rad.to_degrees(),
                    reproj_error_px: p.reproj_error_px,
                    in_front: p.in_front,
                })
                .collect(),
            timings_ms: r.timings,
        }
    }

    /// The report of a rejection.
    pub fn rejected(why: &Rejection, num_matches: usize) -> Self {
        TwoViewReport::Rejected {
            num_matches,
            reason: why.to_string(),
            reason_code: why.code().into(),
        }
    }

    /// A few lines for a person.
    pub fn summary(&self) -> String {
        match self {
            TwoViewReport::Ok {
                width,
                height,
                num_matches,
                focal_px,
                focal_refined,
                hfov_deg,
                focal_observable,
                focal_observability,
                cam2_from_cam1,
                inliers,
                num_in_front,
                mean_reproj_error_px,
                timings_ms,
                ..
            } => {
                let r = &cam2_from_cam1.rotation;
                let angle = ((r[0][0] + r[1][1] + r[2][2] - 1.0) / 2.0)
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees();
                let t = cam2_from_cam1.translation;
                format!(
                    "two-view reconstruction of a {width}×{height} pair: ok\n  \
                     inliers      {} of {num_matches} matches ({num_in_front} points in front of both cameras)\n  \
                     focal        {focal_px:.1} px (horizontal FOV {hfov_deg:.1}°{}), {} (contrast {:.2}, parallax {:.2}°)\n  \
                     rotation     {angle:.3}°\n  \
                     translation  ({:+.3}, {:+.3}, {:+.3})\n  \
                     reprojection {mean_reproj_error_px:.3} px mean\n  \
                     time         {:.2} ms (F {:.2}, focal search and refinement {:.2}, triangulation {:.2})",
                    inliers.len(),
                    if *focal_refined { ", refined" } else { "" },
                    if *focal_observable { "observable" } else { "NOT observable" },
                    focal_observability.contrast,
                    focal_observability.parallax_deg,
                    t[0],
                    t[1],
                    t[2],
                    timings_ms.total_ms,
                    timings_ms.fundamental_ms,
                    timings_ms.focal_search_ms,
                    timings_ms.triangulation_ms,
                )
            }
            TwoViewReport::Rejected {
                num_matches, reason, ..
            } => {
                format!("two-view reconstruction: rejected ({num_matches} matches): {reason}")
            }
        }
    }
}
