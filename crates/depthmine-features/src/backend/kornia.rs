//! kornia-imgproc's pure-Rust SIFT (bit-exact with `cv::SIFT` by its authors' tests).

use kornia_imgproc::features::{sift_detect_and_compute, FirstOctave, SiftConfig, SiftWorkspace};

use crate::error::FeatureError;
use crate::features::Keypoint;
use crate::gray_image::GrayImage;
use crate::options::SiftOptions;

/// Raw SIFT keypoints and descriptors (not yet normalised) of `image`.
pub fn detect_and_compute(image: &GrayImage, options: &SiftOptions) -> Result<(Vec<Keypoint>, Vec<f32>), FeatureError> {
    let config = SiftConfig {
        n_features: 0,
        n_octave_layers: options.octave_layers,
        contrast_threshold: options.contrast_threshold,
        edge_threshold: options.edge_threshold,
        sigma: options.sigma,
    };
    let first = if options.first_octave == 0 {
        FirstOctave::Native
    } else {
        FirstOctave::Double
    };
    // kornia, like OpenCV, works on 0..255 intensities.
    let src: Vec<f32> = image.pixels.iter().map(|&v| (v * 255.0).round()).collect();
    let mut ws = SiftWorkspace::new();
    let feats = sift_detect_and_compute(
        &mut ws,
        &src,
        image.width as usize,
        image.height as usize,
        &config,
        first,
        usize::MAX,
        false,
    )
    .map_err(|e| FeatureError::Backend {
        backend: "kornia",
        message: e.to_string(),
    })?;
    let shift = if first == FirstOctave::Double { 0.25 } else { 0.0 };
    let kps = feats
        .keypoints
        .iter()
        .map(|k| Keypoint {
            x: k.x - shift,
            y: k.y - shift,
            size: k.size,
            angle_rad: k.angle.to_radians(),
            response: k.response,
        })
        .collect();
    Ok((kps, feats.descriptors))
}
