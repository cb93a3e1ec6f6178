//! Depth maps: 16-bit PNG or PGM, scaled to metres; 0 means invalid.

use std::path::Path;

use crate::error::GroundTruthError;

/// A depth map in metres, row-major; invalid pixels are NaN.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMap {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Row-major depth in metres (or the layout's unit), NaN where invalid.
    pub depth_m: Vec<f32>,
}

impl DepthMap {
    /// Depth at the pixel nearest to (x, y), NaN outside the image or where invalid.
    pub fn at_nearest(&self, x: f64, y: f64) -> f32 {
        let (xi, yi) = (x.round(), y.round());
        if xi < 0.0 || yi < 0.0 || xi >= self.width as f64 || yi >= self.height as f64 {
            return f32::NAN;
        }
        self.depth_m[yi as usize * self.width + xi as usize]
    }
}

/// Reads a single-channel 16-bit depth image and multiplies by `metres_per_unit`
/// (0.001 for millimetres, 1/5000 for TUM and ICL-NUIM). 0 and values in `invalid` are NaN.
/// Largest side of a depth image accepted.
const MAX_SIDE: u32 = 1 << 14;

/// Reads a 16-bit depth PNG: `metres_per_unit` per step, the values in `invalid` (and 0) as NaN.
pub fn read_depth_u16(path: &Path, metres_per_unit: f32, invalid: &[u16]) -> Result<DepthMap, GroundTruthError> {
    let mut reader = image::ImageReader::open(path)
        .map_err(|e| GroundTruthError::io(path, e))?
        .with_guessed_format()
        .map_err(|e| GroundTruthError::io(path, e))?;
    // A header's size is checked before the decoder allocates: no depth map is this large.
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    limits.max_alloc = Some(1 << 30);
    reader.limits(limits);
    let img = reader.decode().map_err(|e| GroundTruthError::Image {
        path: path.to_path_buf(),
        source: e,
    })?;
    let luma = match img {
        image::DynamicImage::ImageLuma16(buf) => buf,
        other => {
            return Err(GroundTruthError::format(
                path,
                format!(
                    "expected a 16-bit single-channel depth image, found {:?}",
                    other.color()
                ),
            ))
        }
    };
    let (w, h) = luma.dimensions();
    let depth_m = luma
        .as_raw()
        .iter()
        .map(|&v| {
            if v == 0 || invalid.contains(&v) {
                f32::NAN
            } else {
                f32::from(v) * metres_per_unit
            }
        })
        .collect();
    Ok(DepthMap {
        width: w as usize,
        height: h as usize,
        depth_m,
    })
}

/// Depth from a disparity map: z = `focal_times_baseline` / (d + `doffs`); NaN where unknown.
pub fn depth_from_disparity(disparity: &crate::pfm::PfmImage, focal_times_baseline: f64, doffs: f64) -> DepthMap {
    let depth_m = disparity
        .data
        .iter()
        .step_by(disparity.channels)
        .map(|&d| {
            let z = focal_times_baseline / (f64::from(d) + doffs);
            if d.is_finite() && z.is_finite() && z > 0.0 {
                z as f32
            } else {
                f32::NAN
            }
        })
        .collect();
    DepthMap {
        width: disparity.width,
        height: disparity.height,
        depth_m,
    }
}
