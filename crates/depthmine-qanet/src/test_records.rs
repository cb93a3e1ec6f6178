//! Reconstruction records for the unit tests: the one record literal the test modules share.

use depthmine_dataset::{PointRecord, ReconstructionRecord, TimingsRecord};

/// A record of `frames` on a `width` × `height` image (focal = width) with `points`.
pub(crate) fn record(frames: [u32; 2], width: u32, height: u32, points: Vec<PointRecord>) -> ReconstructionRecord {
    ReconstructionRecord {
        sequence: "s".into(),
        frames,
        width,
        height,
        focal_px: f64::from(width),
        focal_observable: true,
        mean_reproj_error_px: 0.1,
        num_matches: points.len(),
        points,
        gt_quality: None,
        scenario: None,
        timings_ms: TimingsRecord::default(),
    }
}

/// A point at (`x1`, `y1`) and (`x2`, `y2`) with `depths` in the two views; Sampson 0.1 px, angle 2°.
pub(crate) fn point(x1: f64, y1: f64, x2: f64, y2: f64, depths: (Option<f64>, Option<f64>)) -> PointRecord {
    PointRecord {
        x1,
        y1,
        x2,
        y2,
        depth1: depths.0,
        depth2: depths.1,
        sampson_px: 0.1,
        tri_angle_deg: 2.0,
    }
}
