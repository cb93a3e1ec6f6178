//! Two-view reconstruction of a matches array, returned as the JSON document
//! `depthmine two-view --json` prints plus the record QANet scores.

use std::path::PathBuf;

use depthmine_geometry::{
    reconstruct_two_view, ImageSize, MatchesFile, OutlierPolicy, TwoViewError, TwoViewOptions, TwoViewReport,
};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::error;

/// Reconstructs `num_matches` matches (N×4 float64 little-endian bytes: x1, y1, x2, y2 in
/// pixels, centre of the top-left pixel at 0) of a `width × height` pair. Returns
/// `(report_json, record_json_or_None)`: the report is `depthmine two-view --json`'s document,
/// the record (when reconstructed) what `QaNetModel.score` takes.
#[pyfunction]
#[pyo3(signature = (matches, num_matches, width, height, seed=0, threshold_px=1.0, policy="subset", min_points_in_front=8, pose_refinement=true))]
#[allow(clippy::too_many_arguments)] // mirrors the Python keyword arguments one to one
pub fn two_view(
    py: Python<'_>,
    matches: &[u8],
    num_matches: usize,
    width: u32,
    height: u32,
    seed: u64,
    threshold_px: f64,
    policy: &str,
    min_points_in_front: usize,
    pose_refinement: bool,
) -> PyResult<(String, Option<String>)> {
    if num_matches.checked_mul(32) != Some(matches.len()) {
        return Err(error(format!(
            "matches: {} bytes for {num_matches} rows of 4 float64 values",
            matches.len()
        )));
    }
    let rows: Vec<[f64; 4]> = matches
        .chunks_exact(32)
        .map(|r| std::array::from_fn(|k| f64::from_le_bytes(r[8 * k..8 * k + 8].try_into().unwrap_or([0; 8]))))
        .collect();
    let mut options = TwoViewOptions::default().with_seed(seed);
    options.fundamental.outlier_policy = match policy {
        "subset" => OutlierPolicy::Subset,
        "strict" => OutlierPolicy::Strict,
        other => return Err(error(format!("policy {other:?} is not \"subset\" or \"strict\""))),
    };
    if !(threshold_px.is_finite() && threshold_px > 0.0) {
        return Err(error(format!(
            "threshold_px = {threshold_px} must be a positive number"
        )));
    }
    options.fundamental.ransac.threshold = threshold_px;
    options.min_points_in_front = min_points_in_front;
    options.refinement.enabled = pose_refinement;
    let file = MatchesFile {
        width,
        height,
        matches: rows,
    };
    let size = ImageSize { width, height };
    py.detach(|| {
        let matches = file.to_matches();
        match reconstruct_two_view(&matches, size, &options) {
            Ok(r) => {
                let report = TwoViewReport::from_reconstruction(&r, matches.len());
                let record = r.to_record("python".into(), [0, 1], &matches);
                Ok((json(&report)?, Some(json(&record)?)))
            }
            Err(TwoViewError::Rejected(why)) => Ok((json(&TwoViewReport::rejected(&why, matches.len()))?, None)),
            Err(TwoViewError::Input(e)) => Err(error(e)),
        }
    })
}

fn json(v: &impl serde::Serialize) -> PyResult<String> {
    serde_json::to_string(v).map_err(error)
}

/// Reads a matches file (`{"width", "height", "matches": [[x1, y1, x2, y2], …]}`) with the
/// CLI's checks: `(width, height, N×4 float64 bytes, N)`.
#[pyfunction]
pub fn read_matches(py: Python<'_>, path: PathBuf) -> PyResult<(u32, u32, Py<PyBytes>, usize)> {
    let text = std::fs::read_to_string(&path).map_err(|e| error(format!("{}: {e}", path.display())))?;
    let file = MatchesFile::parse(&text).map_err(|e| error(format!("{}: {e}", path.display())))?;
    let bytes: Vec<u8> = file.matches.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    Ok((
        file.width,
        file.height,
        PyBytes::new(py, &bytes).unbind(),
        file.matches.len(),
    ))
}
