//! The global index of a dataset folder (`index.csv`, `records.jsonl`, `failures.jsonl`),
//! rebuilt from the per-video manifests after every run and merge.

use serde::Serialize;

use crate::atomic::write_atomically;
use crate::error::DatasetError;
use crate::layout::{Layout, ManifestScan};
use crate::manifest::{VideoManifest, VideoStatus};

/// Totals of a dataset folder.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DatasetSummary {
    /// Videos with a manifest.
    pub videos: usize,
    /// Of them, failed.
    pub failed: usize,
    /// Images written.
    pub images: usize,
    /// Relative-depth pairs written.
    pub point_pairs: usize,
    /// Manifests left out of the index (unreadable, or with unsafe paths), each with why.
    pub refused: Vec<String>,
}

/// Rewrites `index.csv`, `records.jsonl` and `failures.jsonl` from the manifests (sorted by
/// video id, then frame: the same files however the work was split or resumed).
pub fn rebuild_index(layout: &Layout) -> Result<(Vec<VideoManifest>, DatasetSummary), DatasetError> {
    let ManifestScan { manifests, bad } = layout.read_manifests()?;
    let mut index = String::new();
    let mut records = String::new();
    let mut failures = String::new();
    let mut summary = DatasetSummary {
        refused: bad.iter().map(|b| b.to_string()).collect(),
        ..Default::default()
    };
    for m in &manifests {
        summary.videos += 1;
        if m.status == VideoStatus::Failed {
            summary.failed += 1;
            let line = serde_json::json!({ "input": m.input, "video_id": m.video_id, "reason": m.reason });
            failures.push_str(&line.to_string());
            failures.push('\n');
        }
        let mut images = m.images.clone();
        images.sort_by_key(|r| r.frame);
        for r in &images {
            summary.images += 1;
            summary.point_pairs += r.num_pairs;
            index.push_str(&format!("{},{}\n", r.image_path, r.annotation_path));
            records.push_str(
                &serde_json::to_string(r).map_err(|e| DatasetError::format(layout.records(), e.to_string()))?,
            );
            records.push('\n');
        }
    }
    write_atomically(&layout.index_csv(), index.as_bytes())?;
    write_atomically(&layout.records(), records.as_bytes())?;
    write_atomically(&layout.failures(), failures.as_bytes())?;
    Ok((manifests, summary))
}
