//! The hand-made rankings of paper §4.1 (Table 2), from a record's cues alone.

use depthmine_dataset::ReconstructionRecord;
use serde::Serialize;

/// A hand-made ranking of reconstructions (paper §4.1, Table 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Baseline {
    /// Lower mean reprojection error first.
    ReprojectionError,
    /// More inliers first.
    InlierCount,
    /// Wider median triangulation angle first.
    TriangulationAngle,
    /// Reconstructions whose focal length was observable first (then by inlier count).
    FocalObservability,
}

impl Baseline {
    /// Every hand-made ranking.
    pub const ALL: [Baseline; 4] = [
        Baseline::ReprojectionError,
        Baseline::InlierCount,
        Baseline::TriangulationAngle,
        Baseline::FocalObservability,
    ];

    /// Its name in tables.
    pub fn name(&self) -> &'static str {
        match self {
            Baseline::ReprojectionError => "reprojection_error",
            Baseline::InlierCount => "inlier_count",
            Baseline::TriangulationAngle => "median_triangulation_angle",
            Baseline::FocalObservability => "focal_observability",
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Score of `record` under `baseline` (higher = ranked first).
pub fn baseline_score(record: &ReconstructionRecord, baseline: Baseline) -> f64 {
    match baseline {
        Baseline::ReprojectionError => -record.mean_reproj_error_px,
        Baseline::InlierCount => record.points.len() as f64,
        Baseline::TriangulationAngle => median(record.points.iter().map(|p| p.tri_angle_deg).collect()),
        Baseline::FocalObservability => f64::from(u8::from(record.focal_observable)) * 1e9 + record.points.len() as f64,
    }
}

/// Scores of every record under `baseline`.
pub fn baseline_scores(records: &[ReconstructionRecord], baseline: Baseline) -> Vec<f64> {
    records.iter().map(|r| baseline_score(r, baseline)).collect()
}

/// Every hand-made ranking of `records` evaluated against their GT `quality`.
pub fn evaluate_baselines(
    records: &[ReconstructionRecord],
    quality: &[f64],
) -> Vec<(Baseline, crate::ranking::RankingReport)> {
    Baseline::ALL
        .iter()
        .map(|&b| {
            (
                b,
                crate::ranking::evaluate_ranking(&baseline_scores(records, b), quality),
            )
        })
        .collect()
}
