//! OpenCV's `cv::SIFT` (Debian's libopencv-dev, through the `opencv` crate).

use std::sync::Mutex;

use opencv::core::{no_array, KeyPoint, Mat, Size, Vector, BORDER_DEFAULT, CV_32F};
use opencv::features2d::SIFT;
use opencv::imgproc;
use opencv::prelude::*;
use rayon::prelude::*;

use crate::error::FeatureError;
use crate::features::{Keypoint, DESCRIPTOR_LEN};
use crate::gray_image::GrayImage;
use crate::options::{DescriptorCode, SiftOptions};
use crate::sift_descriptor::{describe, LevelKeypoint, ScaleLevel};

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
    let described;
    let data: &[f32] = match options.descriptor_code {
        DescriptorCode::OpenCv => {
            sift.detect_and_compute(&mat, &no_array(), &mut keypoints, &mut descriptors, false)
                .map_err(cv_err)?;
            descriptors.data_typed::<f32>().map_err(cv_err)?
        }
        DescriptorCode::Depthmine => {
            sift.detect(&mat, &mut keypoints, &no_array()).map_err(cv_err)?;
            described = describe_keypoints(&mat, &keypoints, options)?;
            &described
        }
    };
    let n = keypoints.len();
    if n == 0 {
        return Ok((Vec::new(), Vec::new()));
    }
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

/// Keypoints per rayon task when describing.
const DESCRIBE_CHUNK: usize = 32;

/// The Gaussian scale space `cv::SIFT` builds for `image` (which it upsamples 2× first), as its
/// `createInitialImage` and `buildGaussianPyramid` do in OpenCV 4.6: `octaves × (layers + 3)`
/// float images, octave −1 first.
fn gaussian_pyramid(
    image: &impl MatTraitConst,
    octaves: usize,
    options: &SiftOptions,
) -> Result<Vec<Mat>, FeatureError> {
    let layers = options.octave_layers;
    let sigma = options.sigma;
    let mut gray = Mat::default();
    image.convert_to(&mut gray, CV_32F, 1.0, 0.0).map_err(cv_err)?;
    // The input is taken to be blurred by 0.5 px, so by 1 px once doubled.
    let initial = (sigma as f32 * sigma as f32 - 0.5 * 0.5 * 4.0).max(0.01).sqrt();
    let mut doubled = Mat::default();
    let size = Size::new(gray.cols() * 2, gray.rows() * 2);
    imgproc::resize(&gray, &mut doubled, size, 0.0, 0.0, imgproc::INTER_LINEAR).map_err(cv_err)?;
    let mut base = Mat::default();
    let blur = |src: &Mat, dst: &mut Mat, s: f64| {
        imgproc::gaussian_blur(src, dst, Size::new(0, 0), s, s, BORDER_DEFAULT).map_err(cv_err)
    };
    blur(&doubled, &mut base, f64::from(initial))?;
    // Blur from one layer to the next, so that layer i has σ·k^i in all.
    let k = 2f64.powf(1.0 / layers as f64);
    let step: Vec<f64> = (0..layers + 3)
        .map(|i| {
            if i == 0 {
                sigma
            } else {
                let prev = k.powi(i as i32 - 1) * sigma;
                let total = prev * k;
                (total * total - prev * prev).sqrt()
            }
        })
        .collect();
    let mut pyramid: Vec<Mat> = Vec::with_capacity(octaves * (layers + 3));
    for o in 0..octaves {
        for (i, &s) in step.iter().enumerate() {
            let mut dst = Mat::default();
            if o == 0 && i == 0 {
                dst = base.clone();
            } else if i == 0 {
                let src = &pyramid[(o - 1) * (layers + 3) + layers];
                let half = Size::new(src.cols() / 2, src.rows() / 2);
                imgproc::resize(src, &mut dst, half, 0.0, 0.0, imgproc::INTER_NEAREST).map_err(cv_err)?;
            } else {
                blur(&pyramid[o * (layers + 3) + i - 1], &mut dst, s)?;
            }
            pyramid.push(dst);
        }
    }
    Ok(pyramid)
}

/// OpenCV's packed `KeyPoint::octave`: the octave (−1 = the doubled image), the layer, and the
/// factor from input pixels to that octave's pixels.
fn unpack_octave(packed: i32) -> (i32, usize, f32) {
    let octave = packed & 255;
    let layer = ((packed >> 8) & 255) as usize;
    let octave = if octave < 128 { octave } else { -128 | octave };
    let scale = if octave >= 0 {
        1.0 / (1 << octave) as f32
    } else {
        (1 << -octave) as f32
    };
    (octave, layer, scale)
}

/// Descriptors of OpenCV's `keypoints` of `image`, computed by depthmine's kernel on the scale
/// space OpenCV detected them in (rebuilt here: OpenCV keeps it to itself).
fn describe_keypoints(
    image: &impl MatTraitConst,
    keypoints: &Vector<KeyPoint>,
    options: &SiftOptions,
) -> Result<Vec<f32>, FeatureError> {
    let layers = options.octave_layers;
    let mut located = Vec::with_capacity(keypoints.len());
    let mut octaves = 0usize;
    for kp in keypoints.iter() {
        let (octave, layer, scale) = unpack_octave(kp.octave());
        if octave < -1 || layer > layers + 2 {
            return Err(FeatureError::Backend {
                backend: "opencv",
                message: format!("keypoint of octave {octave}, layer {layer}"),
            });
        }
        let o = (octave + 1) as usize;
        octaves = octaves.max(o + 1);
        let angle = 360.0 - kp.angle();
        let angle = if (angle - 360.0).abs() < f32::EPSILON {
            0.0
        } else {
            angle
        };
        let p = kp.pt();
        located.push(LevelKeypoint {
            level: o * (layers + 3) + layer,
            x: p.x * scale,
            y: p.y * scale,
            angle_deg: angle,
            scale_px: kp.size() * scale * 0.5,
        });
    }
    let pyramid = gaussian_pyramid(image, octaves, options)?;
    let levels = pyramid
        .iter()
        .map(|m| {
            Ok(ScaleLevel {
                pixels: m.data_typed::<f32>().map_err(cv_err)?,
                width: m.cols() as usize,
                height: m.rows() as usize,
            })
        })
        .collect::<Result<Vec<_>, FeatureError>>()?;
    let mut out = vec![0f32; located.len() * DESCRIPTOR_LEN];
    out.par_chunks_mut(DESCRIBE_CHUNK * DESCRIPTOR_LEN)
        .zip(located.par_chunks(DESCRIBE_CHUNK))
        .for_each(|(dst, chunk)| describe(&levels, chunk, dst));
    Ok(out)
}
