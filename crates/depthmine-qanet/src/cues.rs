//! A record's QANet input: per-point and per-reconstruction cues (docs/architecture.md §5), with the
//! fixed transforms (logs) applied here and the learned standardisation stored in the model.

use depthmine_dataset::ReconstructionRecord;
use serde::{Deserialize, Serialize};

/// The paper's per-point cues: x1, y1, x2, y2 in [−1, 1], ln(1 + Sampson px), ln(1 +
/// triangulation angle °).
pub const PAPER_POINT_DIM: usize = 6;
/// Every per-point cue slot: the paper's six, then each view's relative log depth,
/// ln(depth / the record's median depth in that view) clamped to ±[`DEPTH_CUE_LIMIT`] (a point
/// behind a camera at +limit). Beyond the paper and opt-in ([`Ablation::no_depth`]): the
/// paper's network sees where the points are, not the depths the reconstruction gave them.
pub const POINT_DIM: usize = PAPER_POINT_DIM + 2;
/// The bound of the relative log depth cue (e³ ≈ 20 times nearer or farther than the median).
pub const DEPTH_CUE_LIMIT: f64 = 3.0;
/// Points per reconstruction the network sees (an evenly spaced subset in canonical order).
pub const MAX_POINTS: usize = 512;
/// Per-reconstruction cues: ln(focal / width), ln(1 + mean reprojection error px).
pub const RECON_DIM: usize = 2;

/// Which cues a model is trained without (paper Table 3). The default is the paper's model:
/// every paper cue, no depth cue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Ablation {
    /// Without the 2D coordinates.
    pub no_2d: bool,
    /// Without the Sampson distance.
    pub no_sampson: bool,
    /// Without the triangulation angle.
    pub no_angle: bool,
    /// Without the focal length.
    pub no_focal: bool,
    /// Without the mean reprojection error.
    pub no_reproj: bool,
    /// Without the relative depths (the default; `qanet train --depth-cue` turns them on).
    /// Model files written before the cue existed have no such field and never used it.
    #[serde(default = "yes")]
    pub no_depth: bool,
}

fn yes() -> bool {
    true
}

impl Default for Ablation {
    fn default() -> Self {
        Self {
            no_2d: false,
            no_sampson: false,
            no_angle: false,
            no_focal: false,
            no_reproj: false,
            no_depth: true,
        }
    }
}

impl Ablation {
    /// Multiplicative masks over the standardised point and reconstruction cues.
    pub fn masks(&self) -> ([f32; POINT_DIM], [f32; RECON_DIM]) {
        let on = |off: bool| if off { 0.0 } else { 1.0 };
        let (c, d) = (on(self.no_2d), on(self.no_depth));
        (
            [c, c, c, c, on(self.no_sampson), on(self.no_angle), d, d],
            [on(self.no_focal), on(self.no_reproj)],
        )
    }

    /// How many point cues the network's first layer takes: the paper's six, or all with the
    /// depth cue (a model without it has the paper's exact shape, and trains as before).
    pub fn point_dim(&self) -> usize {
        if self.no_depth {
            PAPER_POINT_DIM
        } else {
            POINT_DIM
        }
    }
}

/// The cues of one record, points in a canonical order (sorted by their image coordinates),
/// at most `max_points` of them (evenly spaced in that order): the input never depends on
/// the order the points were listed in.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordCues {
    /// Per point: x1, y1, x2, y2, ln(1 + Sampson px), ln(1 + triangulation angle °), then the
    /// relative log depth in view 1 and view 2 ([`POINT_DIM`]).
    pub points: Vec<[f32; POINT_DIM]>,
    /// ln(f / width), ln(1 + mean reprojection error px).
    pub recon: [f32; RECON_DIM],
}

impl RecordCues {
    /// The cues of a record, on at most `max_points` of its points (evenly spaced in canonical order).
    pub fn from_record(r: &ReconstructionRecord, max_points: usize) -> Self {
        let (hw, hh) = (f64::from(r.width) / 2.0, f64::from(r.height) / 2.0);
        let (cx, cy) = ((f64::from(r.width) - 1.0) / 2.0, (f64::from(r.height) - 1.0) / 2.0);
        let medians = [
            median_depth(r.points.iter().map(|p| p.depth1)),
            median_depth(r.points.iter().map(|p| p.depth2)),
        ];
        let mut pts: Vec<[f32; POINT_DIM]> = r
            .points
            .iter()
            .map(|p| {
                [
                    ((p.x1 - cx) / hw) as f32,
                    ((p.y1 - cy) / hh) as f32,
                    ((p.x2 - cx) / hw) as f32,
                    ((p.y2 - cy) / hh) as f32,
                    p.sampson_px.max(0.0).ln_1p() as f32,
                    p.tri_angle_deg.max(0.0).ln_1p() as f32,
                    relative_log_depth(p.depth1, medians[0]),
                    relative_log_depth(p.depth2, medians[1]),
                ]
            })
            .collect();
        pts.sort_by(|a, b| {
            a.iter()
                .zip(b)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        if pts.len() > max_points {
            let n = pts.len();
            pts = (0..max_points).map(|k| pts[k * n / max_points]).collect();
        }
        let recon = [
            (r.focal_px / f64::from(r.width)).max(1e-6).ln() as f32,
            r.mean_reproj_error_px.max(0.0).ln_1p() as f32,
        ];
        Self { points: pts, recon }
    }
}

/// The median of the positive finite depths (`None` when there is none).
fn median_depth(depths: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let mut d: Vec<f64> = depths.flatten().filter(|d| d.is_finite() && *d > 0.0).collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    Some(*d.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// ln(depth / median) within ±[`DEPTH_CUE_LIMIT`]; a point behind a camera (or without a
/// usable depth) sits at the far limit, where no reconstructed point in front can be.
fn relative_log_depth(depth: Option<f64>, median: Option<f64>) -> f32 {
    match (depth, median) {
        (Some(d), Some(m)) if d.is_finite() && d > 0.0 => (d / m).ln().clamp(-DEPTH_CUE_LIMIT, DEPTH_CUE_LIMIT) as f32,
        _ => DEPTH_CUE_LIMIT as f32,
    }
}

/// Per-cue mean and standard deviation, fitted on a training set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Standardization {
    /// Mean of each point cue.
    #[serde(deserialize_with = "point_means")]
    pub point_mean: [f32; POINT_DIM],
    /// Standard deviation of each point cue.
    #[serde(deserialize_with = "point_stds")]
    pub point_std: [f32; POINT_DIM],
    /// Mean of each reconstruction cue.
    pub recon_mean: [f32; RECON_DIM],
    /// Standard deviation of each reconstruction cue.
    pub recon_std: [f32; RECON_DIM],
}

/// Point cue statistics as written: all [`POINT_DIM`] of them, or the paper's six in files
/// written before the depth cue existed (the missing ones read as the identity, `fill`).
fn point_cue_stats<'de, D: serde::Deserializer<'de>>(d: D, fill: f32) -> Result<[f32; POINT_DIM], D::Error> {
    let values = Vec::<f32>::deserialize(d)?;
    if values.len() != POINT_DIM && values.len() != PAPER_POINT_DIM {
        return Err(serde::de::Error::invalid_length(
            values.len(),
            &"6 or 8 point cue statistics",
        ));
    }
    Ok(std::array::from_fn(|k| values.get(k).copied().unwrap_or(fill)))
}

fn point_means<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f32; POINT_DIM], D::Error> {
    point_cue_stats(d, 0.0)
}

fn point_stds<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f32; POINT_DIM], D::Error> {
    point_cue_stats(d, 1.0)
}

fn mean_std<const D: usize>(rows: impl Iterator<Item = [f32; D]>) -> ([f32; D], [f32; D]) {
    let (mut sum, mut sq, mut n) = ([0f64; D], [0f64; D], 0f64);
    for r in rows {
        for k in 0..D {
            sum[k] += f64::from(r[k]);
            sq[k] += f64::from(r[k]) * f64::from(r[k]);
        }
        n += 1.0;
    }
    let n = n.max(1.0);
    let mean = sum.map(|s| s / n);
    let std: [f64; D] = std::array::from_fn(|k| (sq[k] / n - mean[k] * mean[k]).max(1e-12).sqrt());
    (mean.map(|m| m as f32), std.map(|s| s.max(1e-3) as f32))
}

impl Standardization {
    /// Fits the means and deviations on a training set.
    pub fn fit(set: &[RecordCues]) -> Self {
        let (point_mean, point_std) = mean_std(set.iter().flat_map(|c| c.points.iter().copied()));
        let (recon_mean, recon_std) = mean_std(set.iter().map(|c| c.recon));
        Self {
            point_mean,
            point_std,
            recon_mean,
            recon_std,
        }
    }

    /// One point's cues standardised and ablated (`mask` 0 removes a cue): the one formula
    /// training, the burn network and the CPU scorer all use.
    pub fn point(&self, cues: &[f32; POINT_DIM], mask: &[f32; POINT_DIM]) -> [f32; POINT_DIM] {
        std::array::from_fn(|d| (cues[d] - self.point_mean[d]) / self.point_std[d] * mask[d])
    }

    /// A reconstruction's cues standardised and ablated, as [`Standardization::point`].
    pub fn recon(&self, cues: &[f32; RECON_DIM], mask: &[f32; RECON_DIM]) -> [f32; RECON_DIM] {
        std::array::from_fn(|d| (cues[d] - self.recon_mean[d]) / self.recon_std[d] * mask[d])
    }

    /// No standardisation (means 0, deviations 1).
    pub fn identity() -> Self {
        Self {
            point_mean: [0.0; POINT_DIM],
            point_std: [1.0; POINT_DIM],
            recon_mean: [0.0; RECON_DIM],
            recon_std: [1.0; RECON_DIM],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_records::point;

    /// A record whose point i sits at (i, 0) in both views with depths `depths[i]`.
    fn record(depths: &[(Option<f64>, Option<f64>)]) -> ReconstructionRecord {
        let points = depths
            .iter()
            .enumerate()
            .map(|(i, &d)| point(i as f64, 0.0, i as f64, 0.0, d))
            .collect();
        crate::test_records::record([0, 1], 640, 480, points)
    }

    #[test]
    fn the_depth_cue_is_the_log_depth_relative_to_each_views_median() {
        let c = RecordCues::from_record(
            &record(&[
                (Some(1.0), Some(3.0)),
                (Some(2.0), Some(3.0)),
                (Some(4.0), None),
                (Some(1e6), Some(3.0)),
                (None, Some(1e-6)),
            ]),
            512,
        );
        // Points keep their order (sorted by x1). View 1's median of 1, 2, 4, 1e6 is 4 (upper).
        let d1: Vec<f32> = c.points.iter().map(|p| p[PAPER_POINT_DIM]).collect();
        let d2: Vec<f32> = c.points.iter().map(|p| p[PAPER_POINT_DIM + 1]).collect();
        let near = |a: f32, b: f64| (f64::from(a) - b).abs() < 1e-6;
        assert!(
            near(d1[0], 0.25f64.ln()) && near(d1[1], 0.5f64.ln()) && near(d1[2], 0.0),
            "{d1:?}"
        );
        // Clamped far, and a point behind camera 1 at the far limit.
        assert!(near(d1[3], DEPTH_CUE_LIMIT) && near(d1[4], DEPTH_CUE_LIMIT), "{d1:?}");
        assert!(
            near(d2[0], 0.0) && near(d2[2], DEPTH_CUE_LIMIT) && near(d2[4], -DEPTH_CUE_LIMIT),
            "{d2:?}"
        );
        // Scale-free: the reconstruction's arbitrary unit does not change it.
        let scaled = record(&[(Some(10.0), Some(30.0)), (Some(20.0), Some(30.0)), (Some(40.0), None)]);
        let base = record(&[(Some(1.0), Some(3.0)), (Some(2.0), Some(3.0)), (Some(4.0), None)]);
        assert_eq!(
            RecordCues::from_record(&scaled, 512),
            RecordCues::from_record(&base, 512)
        );
    }

    #[test]
    fn the_paper_model_ignores_the_depth_cue_and_old_statistics_load() {
        let (p, _) = Ablation::default().masks();
        assert_eq!(&p[PAPER_POINT_DIM..], &[0.0, 0.0]);
        assert_eq!(Ablation::default().point_dim(), PAPER_POINT_DIM);
        let with = Ablation {
            no_depth: false,
            ..Ablation::default()
        };
        assert_eq!((with.point_dim(), with.masks().0[POINT_DIM - 1]), (POINT_DIM, 1.0));
        // A file written before the cue: six statistics, no `no_depth`.
        let old = r#"{"point_mean":[1,2,3,4,5,6],"point_std":[1,1,1,1,1,2],"recon_mean":[0,0],"recon_std":[1,1]}"#;
        let s: Standardization = serde_json::from_str(old).expect("old statistics");
        assert_eq!(
            (s.point_mean[5], s.point_mean[7], s.point_std[5], s.point_std[7]),
            (6.0, 0.0, 2.0, 1.0)
        );
        let a: Ablation = serde_json::from_str(
            r#"{"no_2d":false,"no_sampson":false,"no_angle":false,"no_focal":false,"no_reproj":false}"#,
        )
        .expect("old ablation");
        assert_eq!(a, Ablation::default());
        let bad = r#"{"point_mean":[1,2,3],"point_std":[1,1,1],"recon_mean":[0,0],"recon_std":[1,1]}"#;
        assert!(serde_json::from_str::<Standardization>(bad).is_err());
    }
}
