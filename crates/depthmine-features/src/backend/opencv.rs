//! OpenCV's `cv::SIFT` (Debian's libopencv-dev, through the `opencv` crate).

use std::sync::Mutex;

use opencv::core::{no_array, KeyPoint, Mat, Scalar, Size, Vector, CV_32F};
use opencv::features2d::SIFT;
use opencv::imgproc;
use opencv::prelude::*;
use rayon::prelude::*;

use crate::error::FeatureError;
use crate::features::{Keypoint, DESCRIPTOR_LEN};
use crate::gaussian_blur::gaussian_blur;
use crate::gray_image::GrayImage;
use crate::options::{SiftCode, SiftOptions};
use crate::sift_descriptor::{describe, opposite_angle_deg, LevelKeypoint, ScaleLevel};
use crate::sift_detect::{detect, DetectParams, DetectedKeypoint};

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
    // OpenCV's SIFT object only where OpenCV runs a stage.
    let opencv_sift = || {
        SIFT::create(
            0,
            options.octave_layers as i32,
            options.contrast_threshold,
            options.edge_threshold,
            options.sigma,
        )
        .map_err(cv_err)
    };
    let (keypoints, data) = match options.sift_code {
        SiftCode::OpenCv => {
            let mut keypoints = Vector::<KeyPoint>::new();
            let mut descriptors = Mat::default();
            opencv_sift()?
                .detect_and_compute(&mat, &no_array(), &mut keypoints, &mut descriptors, false)
                .map_err(cv_err)?;
            let data = if keypoints.is_empty() {
                Vec::new()
            } else {
                descriptors.data_typed::<f32>().map_err(cv_err)?.to_vec()
            };
            (from_opencv(&keypoints), data)
        }
        SiftCode::OpenCvDetector => {
            let mut keypoints = Vector::<KeyPoint>::new();
            opencv_sift()?
                .detect(&mat, &mut keypoints, &no_array())
                .map_err(cv_err)?;
            let keypoints = from_opencv(&keypoints);
            let octaves = keypoints
                .iter()
                .map(|k| unpack_octave(k.octave).0 + 2)
                .max()
                .unwrap_or(0);
            let pyramid = gaussian_pyramid(&mat, octaves.max(0) as usize, options)?;
            let data = describe_keypoints(&levels_of(&pyramid)?, &keypoints, options)?;
            (keypoints, data)
        }
        SiftCode::Depthmine => {
            let pyramid = gaussian_pyramid(&mat, octave_count(input.width, input.height), options)?;
            let levels = levels_of(&pyramid)?;
            let params = DetectParams {
                octave_layers: options.octave_layers,
                contrast_threshold: options.contrast_threshold as f32,
                edge_threshold: options.edge_threshold as f32,
                sigma: options.sigma as f32,
            };
            let keypoints = detect(&levels, &params);
            let data = describe_keypoints(&levels, &keypoints, options)?;
            (keypoints, data)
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
        .map(|k| Keypoint {
            x: k.x * scale - shift + (scale - 1.0) * 0.5,
            y: k.y * scale - shift + (scale - 1.0) * 0.5,
            size: k.size * scale,
            angle_rad: k.angle.to_radians(),
            response: k.response,
        })
        .collect();
    Ok((kps, data))
}

/// Keypoints per rayon task when describing.
const DESCRIBE_CHUNK: usize = 32;

/// The Gaussian scale space `cv::SIFT` builds for `image` (which it upsamples 2× first), as its
/// `createInitialImage` and `buildGaussianPyramid` do in OpenCV 4.6: `octaves × (layers + 3)`
/// float images, octave −1 first. The blurs are [`gaussian_blur`]'s (OpenCV's bits).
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
    // The row pass's buffer, shared by every blur of the pyramid.
    let mut scratch = Vec::new();
    blur(&doubled, &mut base, f64::from(initial), &mut scratch)?;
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
                blur(&pyramid[o * (layers + 3) + i - 1], &mut dst, s, &mut scratch)?;
            }
            pyramid.push(dst);
        }
    }
    Ok(pyramid)
}

/// `cv::GaussianBlur(src, dst, Size(0, 0), sigma, sigma)` of a float image, by
/// [`gaussian_blur`] with OpenCV's own kernel (the same bits as OpenCV's portable build).
fn blur(src: &Mat, dst: &mut Mat, sigma: f64, scratch: &mut Vec<f32>) -> Result<(), FeatureError> {
    // OpenCV's kernel size for float images: ±4σ, odd.
    let ksize = ((sigma * 4.0 * 2.0 + 1.0).round_ties_even() as i32) | 1;
    let kernel = imgproc::get_gaussian_kernel(ksize, sigma, CV_32F).map_err(cv_err)?;
    let kernel = kernel.data_typed::<f32>().map_err(cv_err)?;
    let (rows, cols) = (src.rows(), src.cols());
    *dst = Mat::new_rows_cols_with_default(rows, cols, CV_32F, Scalar::all(0.0)).map_err(cv_err)?;
    gaussian_blur(
        src.data_typed::<f32>().map_err(cv_err)?,
        cols as usize,
        rows as usize,
        kernel,
        dst.data_typed_mut::<f32>().map_err(cv_err)?,
        scratch,
    );
    Ok(())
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

/// OpenCV's keypoints as plain values.
fn from_opencv(keypoints: &Vector<KeyPoint>) -> Vec<DetectedKeypoint> {
    keypoints
        .iter()
        .map(|k| DetectedKeypoint {
            x: k.pt().x,
            y: k.pt().y,
            size: k.size(),
            angle: k.angle(),
            response: k.response(),
            octave: k.octave(),
        })
        .collect()
}

/// The number of octaves `cv::SIFT` builds for a `width × height` input it doubles first.
fn octave_count(width: u32, height: u32) -> usize {
    let side = f64::from(width.min(height) * 2);
    ((side.ln() / 2f64.ln() - 2.0).round_ties_even() as i64 + 1).max(1) as usize
}

/// The pyramid's images as slices.
fn levels_of(pyramid: &[Mat]) -> Result<Vec<ScaleLevel<'_>>, FeatureError> {
    pyramid
        .iter()
        .map(|m| {
            Ok(ScaleLevel {
                pixels: m.data_typed::<f32>().map_err(cv_err)?,
                width: m.cols() as usize,
                height: m.rows() as usize,
            })
        })
        .collect()
}

/// Descriptors of `keypoints` (OpenCV's packing of octave and layer) on the scale space
/// `levels` they were detected in, by depthmine's kernel.
fn describe_keypoints(
    levels: &[ScaleLevel<'_>],
    keypoints: &[DetectedKeypoint],
    options: &SiftOptions,
) -> Result<Vec<f32>, FeatureError> {
    let layers = options.octave_layers;
    let mut located = Vec::with_capacity(keypoints.len());
    for kp in keypoints {
        let (octave, layer, scale) = unpack_octave(kp.octave);
        let level = ((octave + 1) as usize) * (layers + 3) + layer;
        if octave < -1 || layer > layers + 2 || level >= levels.len() {
            return Err(FeatureError::Backend {
                backend: "opencv",
                message: format!("keypoint of octave {octave}, layer {layer}"),
            });
        }
        located.push(LevelKeypoint {
            level,
            x: kp.x * scale,
            y: kp.y * scale,
            angle_deg: opposite_angle_deg(kp.angle),
            scale_px: kp.size * scale * 0.5,
        });
    }
    let mut out = vec![0f32; located.len() * DESCRIPTOR_LEN];
    out.par_chunks_mut(DESCRIBE_CHUNK * DESCRIPTOR_LEN)
        .zip(located.par_chunks(DESCRIBE_CHUNK))
        .for_each(|(dst, chunk)| describe(levels, chunk, dst));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded texture of blobs and edges at several scales, 8-bit.
    fn texture(width: u32, height: u32, seed: u64) -> GrayImage {
        let mut s = seed | 1;
        let mut next = || crate::sift_descriptor::tests::xorshift(&mut s);
        let blobs: Vec<(f32, f32, f32, f32)> = (0..300)
            .map(|_| {
                (
                    next() * width as f32,
                    next() * height as f32,
                    1.5 + next() * 10.0,
                    next() * 2.0 - 1.0,
                )
            })
            .collect();
        let pixels: Vec<u8> = (0..width * height)
            .map(|k| {
                let (x, y) = ((k % width) as f32, (k / width) as f32);
                let v: f32 = blobs
                    .iter()
                    .map(|&(bx, by, r, a)| a * (-((x - bx).powi(2) + (y - by).powi(2)) / (2.0 * r * r)).exp())
                    .sum();
                (128.0 + 90.0 * v.tanh()).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        GrayImage::from_luma8(width, height, &pixels, "texture").expect("a valid image")
    }

    #[test]
    fn the_pyramid_blur_gives_opencvs_bits() {
        set_portable_simd(true).expect("portable OpenCV");
        // The pyramid's sigmas (initial blur, then layer to layer), on images as large as a
        // frame and smaller than the kernel.
        let sigmas = [
            1.249_f64,
            1.226_273_5,
            1.545_007_7,
            1.946_587_8,
            2.452_547,
            3.090_015_5,
            0.7,
        ];
        let frame = texture(640, 360, 3).to_u8();
        // One row-pass buffer for every size, as in a pyramid.
        let mut scratch = Vec::new();
        for (w, h) in [(640usize, 360usize), (37, 23), (9, 5), (1, 6), (16, 2), (7, 1)] {
            // The top-left corner of the frame's texture.
            let bytes: Vec<u8> = frame
                .chunks_exact(640)
                .take(h)
                .flat_map(|row| row[..w].to_vec())
                .collect();
            let mat = Mat::new_rows_cols_with_data(h as i32, w as i32, &bytes).expect("a Mat");
            let mut gray = Mat::default();
            mat.convert_to(&mut gray, CV_32F, 1.0, 0.0).expect("converts");
            for &sigma in &sigmas {
                let mut theirs = Mat::default();
                imgproc::gaussian_blur(
                    &gray,
                    &mut theirs,
                    Size::new(0, 0),
                    sigma,
                    sigma,
                    opencv::core::BORDER_DEFAULT,
                )
                .expect("OpenCV blurs");
                let mut ours = Mat::default();
                blur(&gray, &mut ours, sigma, &mut scratch).expect("blurs");
                let (a, b) = (
                    ours.data_typed::<f32>().expect("f32"),
                    theirs.data_typed::<f32>().expect("f32"),
                );
                assert_eq!(a.len(), b.len());
                let differing = a.iter().zip(b).filter(|(x, y)| x.to_bits() != y.to_bits()).count();
                assert_eq!(
                    differing,
                    0,
                    "{w}×{h}, σ {sigma}: {differing} of {} values differ",
                    a.len()
                );
            }
        }
    }

    fn run(image: &GrayImage, code: SiftCode, first_octave: i32) -> (Vec<Keypoint>, Vec<f32>) {
        let options = SiftOptions {
            sift_code: code,
            first_octave,
            ..SiftOptions::default()
        };
        let (mut kps, raw) = detect_and_compute(image, &options).expect("SIFT runs");
        // Pair keypoints with their descriptors, in one order for both codes.
        let mut rows: Vec<(Keypoint, Vec<f32>)> = kps
            .drain(..)
            .zip(raw.chunks(DESCRIPTOR_LEN).map(<[f32]>::to_vec))
            .collect();
        rows.sort_by(|a, b| {
            (a.0.y, a.0.x, a.0.size, a.0.angle_rad)
                .partial_cmp(&(b.0.y, b.0.x, b.0.size, b.0.angle_rad))
                .expect("finite")
        });
        let kps = rows.iter().map(|r| r.0).collect();
        (kps, rows.into_iter().flat_map(|r| r.1).collect())
    }

    #[test]
    fn depthmine_sift_finds_opencvs_keypoints_and_descriptors() {
        for (first_octave, seed) in [(0, 3), (-1, 5)] {
            let image = texture(384, 288, seed);
            let (ours, ours_desc) = run(&image, SiftCode::Depthmine, first_octave);
            let (theirs, theirs_desc) = run(&image, SiftCode::OpenCv, first_octave);
            assert!(theirs.len() > 100, "a textured image has keypoints: {}", theirs.len());
            let same: Vec<(usize, usize)> = ours
                .iter()
                .enumerate()
                .filter_map(|(i, k)| theirs.iter().position(|t| t == k).map(|j| (i, j)))
                .collect();
            // Positions, scales and responses are OpenCV's to the bit; an orientation may
            // differ in its last bits (the weights' exponential), which moves the keypoint's
            // angle but not its location.
            let located = ours
                .iter()
                .filter(|k| {
                    theirs
                        .iter()
                        .any(|t| t.x == k.x && t.y == k.y && t.size == k.size && t.response == k.response)
                })
                .count();
            assert_eq!(ours.len(), theirs.len(), "first octave {first_octave}");
            assert!(
                located == ours.len(),
                "{located} of {} located as OpenCV does",
                ours.len()
            );
            assert!(
                same.len() * 100 >= theirs.len() * 90,
                "{} of {} identical",
                same.len(),
                theirs.len()
            );
            for (i, j) in same {
                let a = &ours_desc[i * DESCRIPTOR_LEN..][..DESCRIPTOR_LEN];
                let b = &theirs_desc[j * DESCRIPTOR_LEN..][..DESCRIPTOR_LEN];
                let worst = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0f32, f32::max);
                assert!(worst <= 3.0, "descriptor values differ by {worst} of 255");
            }
        }
    }

    #[test]
    fn the_octave_count_is_opencvs() {
        // cvRound(log2(min side of the doubled image) − 2) + 1.
        assert_eq!(octave_count(320, 180), 7);
        assert_eq!(octave_count(640, 480), 9);
        assert_eq!(octave_count(16, 16), 4);
    }
}
