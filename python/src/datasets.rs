//! The index of a YouTube3D-format folder and the samples of a DIW CSV, read with the same
//! checks as the Rust tools (paths stay inside the dataset, every file exists).

use std::path::PathBuf;

use pyo3::prelude::*;

use crate::error;

/// `(image_path, annotation_path, record_json_or_None)` per line of `root/index.csv`.
#[pyfunction]
pub fn youtube3d_entries(py: Python<'_>, root: PathBuf) -> PyResult<Vec<(PathBuf, PathBuf, Option<String>)>> {
    let entries = py
        .detach(|| depthmine_export::read_dataset_entries(&root))
        .map_err(error)?;
    Ok(entries
        .into_iter()
        .map(|e| (e.image, e.annotation, e.record.map(|r| r.to_string())))
        .collect())
}

/// `(image_path, [y_A, x_A, y_B, x_B, r])` per image of a DIW CSV (coordinates in [0, 1] as
/// `(pixel + 0.5) / size`); relative image paths resolve against `image_root` when given,
/// else against the CSV's folder.
#[pyfunction]
#[pyo3(signature = (csv, image_root=None))]
pub fn diw_samples(py: Python<'_>, csv: PathBuf, image_root: Option<PathBuf>) -> PyResult<Vec<(PathBuf, [f32; 5])>> {
    let samples = py
        .detach(|| match &image_root {
            Some(root) => depthmine_depth::read_diw_csv_with_images(&csv, root),
            None => depthmine_depth::read_diw_csv(&csv),
        })
        .map_err(error)?;
    samples
        .into_iter()
        .map(|s| {
            let p = s
                .pairs
                .first()
                .ok_or_else(|| error(format!("{}: a sample without a pair", s.image.display())))?;
            Ok((s.image, [p.y_a, p.x_a, p.y_b, p.x_b, f32::from(p.relation)]))
        })
        .collect()
}
