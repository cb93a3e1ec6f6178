//! OpenCV's `cv::SIFT` (Debian's libopencv-dev, through the `opencv` crate).

use std::sync::Mutex;

use opencv::core::{no_array, KeyPoint, Mat, Vector};
use opencv::features2d::SIFT;
use opencv::prelude::*;

use crate::error::FeatureError;
use crate::features::{Keypoint, DESCRIPTOR_LEN};
use crate::gray_image::GrayImage;
use crate::options::SiftOptions;

fn cv_err(e: opencv::Error) -> FeatureError {
    FeatureError::Backend {
        backend: "opencv",
        message: e.to_string(),
    }
}

/// Sets the number of threads OpenCV's parallel loops use (process-wide; 0 = OpenCV's choice).
pub fn set_threads(threads: usize) {
    // The return value only reports invalid counts, which usize cannot express.
    let _ = opencv::core::set_num_threads(i32::try_from(threads).unwrap_or(i32::MAX));
}

/// The portable setting last given to OpenCV (`None`: never): `cv::setUseOptimized` is called
/// only on a change. A mutex, not an atomic: a second thread must not start SIFT while the
/// first is still switching OpenCV over (its first frames would use the other kernels).
static PORTABLE: Mutex<Option<bool>> = Mutex::new(None);

/// Process-wide in OpenCV (`cv::setUseOptimized`): off makes every dispatched kernel take its
/// baseline path (and turns off IPP and OpenCL, which SIFT on the CPU does not use).
fn set_portable_simd(portable: bool) -> Result<(), FeatureError> {
    let mut current = PORTABLE.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if *current != Some(portable) {
        opencv::core::set_use_optimized(!portable).map_err(cv_err)?;
        *current = Some(portable);
    }
    Ok(())
}

/// Raw SIFT keypoints and descriptors (not yet normalised) of `image`.
pub fn detect_and_compute(image: &GrayImage, options: &SiftOptions) -> Result<(Vec<Keypoint>, Vec<f32>), FeatureError> {
    set_portable_simd(options.portable_simd)?;
    // first_octave 0 is OpenCV's pipeline (which always upsamples) on a half-size image;
    // coordinates are scaled back below.
    let (input, scale) = if options.first_octave == 0 {
        (image.half(), 2.0f32)
    } else {
        (image.clone(), 1.0)
    };
    let bytes = input.to_u8();
    let mat = Mat::new_rows_cols_with_data(input.height as i32, input.width as i32, &bytes).map_err(cv_err)?;
    let mut sift = SIFT::create(
        0,
        options.octave_layers as i32,
        options.contrast_threshold,
        options.edge_threshold,
        options.sigma,
    )
    .map_err(cv_err)?;
    let mut keypoints = Vector::<KeyPoint>::new();
    let mut descriptors = Mat::default();
    sift.detect_and_compute(&mat, &no_array(), &mut keypoints, &mut descriptors, false)
        .map_err(cv_err)?;
    let n = keypoints.len();
    if n == 0 {
        return Ok((Vec::new(), Vec::new()));
    }
    let data: &[f32] = descriptors.data_typed::<f32>().map_err(cv_err)?;
    if data.len() != n * DESCRIPTOR_LEN {
        return Err(FeatureError::Backend {
            backend: "opencv",
            message: format!("{} descriptor values for {n} keypoints", data.len()),
        });
    }
    // Upsampled by 2 with pixel centres at integers: a keypoint at x′ in the doubled image lies
    // at x′/2 − 0.25 in the input, not x′/2 (OpenCV halves without the shift).
    let shift = 0.25 * scale;
    let kps = keypoints
        .iter()
        .map(|k| {
            let p = k.pt();
            Keypoint {
                x: p.x * scale - shift + (scale - 1.0) * 0.5,
                y: p.y * scale - shift + (scale - 1.0) * 0.5,
                size: k.size() * scale,
                angle_rad: k.angle().to_radians(),
                response: k.response(),
            }
        })
        .collect();
    Ok((kps, data.to_vec()))
}
