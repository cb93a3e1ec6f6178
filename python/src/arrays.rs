//! Files and arrays: `.npy` annotations, RGB images, WHDR of a depth map.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::error;

/// Reads a float32 `.npy` file (every header size checked against the bytes present):
/// `(shape, little-endian bytes)`.
#[pyfunction]
pub fn read_npy_f32(py: Python<'_>, path: PathBuf) -> PyResult<(Vec<usize>, Py<PyBytes>)> {
    let a = py.detach(|| depthmine_dataset::read_npy_f32(&path)).map_err(error)?;
    let bytes: Vec<u8> = a.data.iter().flat_map(|v| v.to_le_bytes()).collect();
    Ok((a.shape, PyBytes::new(py, &bytes).unbind()))
}

/// Decodes an image file to 8-bit RGB: `(height, width, bytes)` in row-major HxWx3 order.
#[pyfunction]
pub fn decode_rgb(py: Python<'_>, path: PathBuf) -> PyResult<(u32, u32, Py<PyBytes>)> {
    let img = py
        .detach(|| -> Result<image::RgbImage, String> {
            let reader = image::ImageReader::open(&path)
                .and_then(|r| r.with_guessed_format())
                .map_err(|e| format!("{}: {e}", path.display()))?;
            // The library's default limits refuse absurd sizes before allocating.
            let img = reader.decode().map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(img.to_rgb8())
        })
        .map_err(error)?;
    let (w, h) = img.dimensions();
    Ok((h, w, PyBytes::new(py, img.as_raw()).unbind()))
}

/// WHDR (%) of a depth map (`height × width` float32 little-endian bytes, larger = farther)
/// on `pairs` (5×N float32 bytes: y_A, x_A, y_B, x_B in [0, 1], r = +1 when A is farther):
/// `(whdr_percent, ordinal_pairs_counted)`.
#[pyfunction]
pub fn whdr(depth: &[u8], height: usize, width: usize, pairs: &[u8], num_pairs: usize) -> PyResult<(f64, usize)> {
    let depth = f32s(depth, height.checked_mul(width), "depth map")?;
    let p = f32s(pairs, num_pairs.checked_mul(5), "pairs")?;
    let out = depthmine_depth::annotation_pairs(&p, num_pairs).map_err(error)?;
    if depth.is_empty() {
        return Err(error("the depth map is empty"));
    }
    let r = depthmine_depth::whdr(&depth, width, height, &out);
    Ok((r.whdr, r.pairs))
}

fn f32s(bytes: &[u8], count: Option<usize>, what: &str) -> PyResult<Vec<f32>> {
    let count = count.ok_or_else(|| error(format!("{what}: size overflows")))?;
    if count.checked_mul(4) != Some(bytes.len()) {
        return Err(error(format!(
            "{what}: {} bytes for {count} float32 values",
            bytes.len()
        )));
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}
