//! A record's QANet input: per-point and per-reconstruction cues (docs/architecture.md §5), with the
//! fixed transforms (logs) applied here and the learned standardisation stored in the model.

use depthmine_dataset::ReconstructionRecord;
use serde::{Deserialize, Serialize};

/// Per-point cues: x1, y1, x2, y2 in [−1, 1], ln(1 + Sampson px), ln(1 + triangulation angle °).
pub const POINT_DIM: usize = 6;
/// Points per reconstruction the network sees (an evenly spaced subset in canonical order).
pub const MAX_POINTS: usize = 512;
/// Per-reconstruction cues: ln(focal / width), ln(1 + mean reprojection error px).
pub const RECON_DIM: usize = 2;

/// Which cues a model is trained without (paper Table 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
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
}

impl Ablation {
    /// Multiplicative masks over the standardised point and reconstruction cues.
    pub fn masks(&self) -> ([f32; POINT_DIM], [f32; RECON_DIM]) {
        let on = |off: bool| if off { 0.0 } else { 1.0 };
        let c = on(self.no_2d);
        (
            [c, c, c, c, on(self.no_sampson), on(self.no_angle)],
            [on(self.no_focal), on(self.no_reproj)],
        )
    }
}

/// The cues of one record, points in a canonical order (sorted by their image coordinates),
/// at most `max_points` of them (evenly spaced in that order): the input never depends on
/// the order the points were listed in.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordCues {
    /// Per point: x1, y1, x2, y2, ln(1 + Sampson px), ln(1 + triangulation angle °).
    pub points: Vec<[f32; POINT_DIM]>,
    /// ln(f / width), ln(1 + mean reprojection error px).
    pub recon: [f32; RECON_DIM],
}

impl RecordCues {
    /// The cues of a record, on at most `max_points` of its points (evenly spaced in canonical order).
    pub fn from_record(r: &ReconstructionRecord, max_points: usize) -> Self {
        let (hw, hh) = (f64::from(r.width) / 2.0, f64::from(r.height) / 2.0);
        let (cx, cy) = ((f64::from(r.width) - 1.0) / 2.0, (f64::from(r.height) - 1.0) / 2.0);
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

/// Per-cue mean and standard deviation, fitted on a training set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Standardization {
    /// Mean of each point cue.
    pub point_mean: [f32; POINT_DIM],
    /// Standard deviation of each point cue.
    pub point_std: [f32; POINT_DIM],
    /// Mean of each reconstruction cue.
    pub recon_mean: [f32; RECON_DIM],
    /// Standard deviation of each reconstruction cue.
    pub recon_std: [f32; RECON_DIM],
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
