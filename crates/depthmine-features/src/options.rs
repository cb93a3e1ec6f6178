//! Options of SIFT extraction and matching, with documented defaults.

use serde::{Deserialize, Serialize};

use crate::error::FeatureError;

/// Which SIFT implementation runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// OpenCV's `cv::SIFT` (cargo feature `opencv`, on by default).
    OpenCv,
    /// kornia-imgproc's pure-Rust SIFT (cargo feature `kornia`).
    Kornia,
}

impl Backend {
    /// The name used on the command line (`opencv`, `kornia`).
    pub fn name(&self) -> &'static str {
        match self {
            Backend::OpenCv => "opencv",
            Backend::Kornia => "kornia",
        }
    }

    /// Backends compiled into this build, the default first.
    pub fn available() -> Vec<Backend> {
        let mut v = Vec::new();
        if cfg!(feature = "opencv") {
            v.push(Backend::OpenCv);
        }
        if cfg!(feature = "kornia") {
            v.push(Backend::Kornia);
        }
        v
    }

    /// The default backend of this build: OpenCV when compiled in, else kornia.
    pub fn default_available() -> Option<Backend> {
        Self::available().first().copied()
    }
}

/// Which code runs SIFT's stages on the scale space OpenCV builds (the `opencv` backend).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SiftCode {
    /// depthmine's detector (`sift_detect`) and descriptor (`sift_descriptor`): OpenCV 4.6's
    /// algorithms on one scale space built with OpenCV's `resize` and `GaussianBlur`, the
    /// same bits on every CPU (the default). ~97 % of the keypoints are OpenCV's to the bit,
    /// the rest differ in the last bits of an orientation.
    #[default]
    Depthmine,
    /// OpenCV's `detect`, then depthmine's descriptor on a scale space rebuilt for it.
    OpenCvDetector,
    /// OpenCV's `detectAndCompute`.
    OpenCv,
}

/// Which keypoints a cap keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CapOrder {
    /// The largest scales, dropping the smallest first (as COLMAP does); the strongest response
    /// among equal sizes. Fine-scale keypoints are the most numerous and the least repeatable
    /// between views, so this keeps the matchable ones (the default).
    #[default]
    LargestScales,
    /// The strongest DoG responses (OpenCV's `nfeatures`): they cluster at the finest scales,
    /// and on large frames few of them repeat in the other view.
    Strongest,
}

/// Image area at which the keypoint cap is `max_features` (640 × 480 pixels).
pub const CAP_REFERENCE_PIXELS: u64 = 640 * 480;

/// SIFT extraction options. Defaults are `cv::SIFT::create`'s, except the contrast threshold
/// (COLMAP's, which the paper used) and a keypoint cap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SiftOptions {
    /// Keep at most this many keypoints on a 640 × 480 image ([`CAP_REFERENCE_PIXELS`]); on a
    /// larger one the cap grows with the area (`cap_scales_with_area`). Default 4096.
    pub max_features: usize,
    /// Which keypoints the cap keeps. Default [`CapOrder::LargestScales`].
    #[serde(default)]
    pub cap_order: CapOrder,
    /// Scale the cap with the image area (never below `max_features`): a frame of 4× the
    /// pixels keeps up to 4× the keypoints. Default true.
    #[serde(default = "portable_by_default")]
    pub cap_scales_with_area: bool,
    /// −1: upsample the image 2× before the pyramid (OpenCV's, COLMAP's and VLFeat's default);
    /// 0: start at the input resolution (about 3× faster, roughly half the keypoints). Default −1.
    pub first_octave: i32,
    /// Layers per octave. Default 3.
    pub octave_layers: usize,
    /// DoG contrast threshold in OpenCV's units (divided by `octave_layers` inside). Default 0.02:
    /// COLMAP's peak threshold 0.02/3 in OpenCV's terms (OpenCV's own default 0.04 finds about
    /// half as many keypoints, too few on low-texture video frames).
    pub contrast_threshold: f64,
    /// Edge (principal-curvature ratio) threshold. Default 10.
    pub edge_threshold: f64,
    /// Blur of the base image. Default 1.6.
    pub sigma: f64,
    /// RootSIFT (L1-normalise, square root; Arandjelović & Zisserman 2012), else L2-normalised SIFT. Default true.
    pub root_sift: bool,
    /// Run OpenCV's baseline (SSE2/SSE3) kernels instead of those it picks for this CPU at run
    /// time (AVX2, FMA3): keypoints and descriptors are then the same bits on every x86-64
    /// machine, at ~11 % more SIFT time (rubberwhale 584×388: 113 vs 101 ms; Motorcycle 741×500:
    /// 173 vs 157 ms, one thread). With AVX2 kernels the same image gives other keypoints
    /// (2966 vs 2969 on rubberwhale). Default true. (kornia has no run-time dispatch.)
    #[serde(default = "portable_by_default")]
    pub portable_simd: bool,
    /// Whose code detects and describes (the `opencv` backend). Default
    /// [`SiftCode::Depthmine`]. (kornia runs its own.)
    #[serde(default)]
    pub sift_code: SiftCode,
}

fn portable_by_default() -> bool {
    true
}

impl Default for SiftOptions {
    fn default() -> Self {
        Self {
            max_features: 4096,
            cap_order: CapOrder::LargestScales,
            cap_scales_with_area: true,
            first_octave: -1,
            octave_layers: 3,
            contrast_threshold: 0.02,
            edge_threshold: 10.0,
            sigma: 1.6,
            root_sift: true,
            portable_simd: true,
            sift_code: SiftCode::Depthmine,
        }
    }
}

impl SiftOptions {
    /// The keypoint cap for an image of `width × height`.
    pub fn cap_for(&self, width: u32, height: u32) -> usize {
        if !self.cap_scales_with_area {
            return self.max_features;
        }
        let pixels = u64::from(width) * u64::from(height);
        let scaled = (self.max_features as u128 * u128::from(pixels)).div_ceil(u128::from(CAP_REFERENCE_PIXELS));
        usize::try_from(scaled).unwrap_or(usize::MAX).max(self.max_features)
    }

    /// Checks the options (an error says which one is out of range).
    pub fn validate(&self) -> Result<(), FeatureError> {
        let bad = |m: &str| Err(FeatureError::InvalidOptions(m.to_string()));
        if self.max_features == 0 {
            return bad("max_features must be positive");
        }
        if !(self.first_octave == -1 || self.first_octave == 0) {
            return bad("first_octave must be -1 or 0");
        }
        if self.octave_layers == 0 || self.octave_layers > 10 {
            return bad("octave_layers must be in 1..=10");
        }
        if self.contrast_threshold.is_nan()
            || self.contrast_threshold < 0.0
            || self.edge_threshold.is_nan()
            || self.edge_threshold <= 0.0
            || self.sigma.is_nan()
            || self.sigma <= 0.0
        {
            return bad("thresholds and sigma must be positive");
        }
        Ok(())
    }
}

/// Matching options: exact nearest neighbours, Lowe's ratio test, a distance cap, the mutual check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MatchOptions {
    /// Lowe's ratio: best distance < ratio × second best. Default 0.8.
    pub ratio: f32,
    /// Largest L2 distance between the (unit-norm) descriptors of a match. Default 0.7.
    pub max_distance: f32,
    /// Keep a match only if each keypoint is the other's nearest neighbour. Default true.
    pub mutual_check: bool,
}

impl Default for MatchOptions {
    fn default() -> Self {
        Self {
            ratio: 0.8,
            max_distance: 0.7,
            mutual_check: true,
        }
    }
}

impl MatchOptions {
    /// Checks the options (an error says which one is out of range).
    pub fn validate(&self) -> Result<(), FeatureError> {
        if self.ratio.is_nan() || self.ratio <= 0.0 || self.ratio > 1.0 {
            return Err(FeatureError::InvalidOptions("ratio must be in (0, 1]".into()));
        }
        if self.max_distance.is_nan() || self.max_distance <= 0.0 {
            return Err(FeatureError::InvalidOptions("max_distance must be positive".into()));
        }
        Ok(())
    }
}
