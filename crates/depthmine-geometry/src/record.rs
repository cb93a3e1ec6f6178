//! A reconstruction as the record format of `depthmine-dataset` writes it.

use depthmine_dataset::{PointRecord, ReconstructionRecord, TimingsRecord};

use crate::two_view::Reconstruction;
use crate::types::Match;

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl Reconstruction {
    /// This reconstruction as a record of the sequence `sequence`, frames `frames`, made from
    /// `matches` (the same slice the reconstruction used).
    pub fn to_record(&self, sequence: String, frames: [u32; 2], matches: &[Match]) -> ReconstructionRecord {
        let recon = self;
        let points = recon
            .points
            .iter()
            .map(|p| {
                let m = &matches[p.match_index];
                PointRecord {
                    x1: m.point_in_image1.x,
                    y1: m.point_in_image1.y,
                    x2: m.point_in_image2.x,
                    y2: m.point_in_image2.y,
                    depth1: if p.in_front { finite(p.depth_in_cam1) } else { None },
                    depth2: if p.in_front { finite(p.depth_in_cam2) } else { None },
                    sampson_px: p.sampson_px,
                    tri_angle_deg: if p.tri_angle_rad.is_finite() {
                        p.tri_angle_rad.to_degrees()
                    } else {
                        0.0
                    },
                }
            })
            .collect();
        ReconstructionRecord {
            sequence,
            frames,
            width: recon.image_size.width,
            height: recon.image_size.height,
            focal_px: recon.focal_px,
            focal_observable: recon.focal_observability.observable,
            mean_reproj_error_px: recon.mean_reproj_error_px,
            num_matches: matches.len(),
            points,
            gt_quality: None,
            scenario: None,
            timings_ms: TimingsRecord {
                two_view: recon.timings,
                ..Default::default()
            },
        }
    }
}
