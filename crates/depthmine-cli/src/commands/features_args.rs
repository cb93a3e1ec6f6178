//! Feature-extraction and matching flags shared by `match` and `reconstruct`.

use clap::{Args, ValueEnum};
use depthmine_features::{Backend, CapOrder, MatchOptions, SiftCode, SiftOptions};

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum BackendArg {
    /// OpenCV's SIFT and BFMatcher (default when compiled in).
    Opencv,
    /// kornia's pure-Rust SIFT.
    Kornia,
}

/// Which keypoints a cap keeps.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum CapOrderArg {
    /// Drop the smallest scales first.
    LargestScales,
    /// Keep the strongest DoG responses.
    Strongest,
}

/// Whose code runs SIFT on OpenCV's scale space.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SiftCodeArg {
    /// depthmine's detector and descriptor.
    Depthmine,
    /// OpenCV's detector, depthmine's descriptor.
    OpencvDetector,
    /// OpenCV's detectAndCompute.
    Opencv,
}

#[derive(Debug, Args)]
pub struct FeatureArgs {
    /// SIFT implementation.
    #[arg(long, value_enum)]
    pub backend: Option<BackendArg>,
    /// Keep at most this many keypoints on a 640×480 image; the cap grows with the image area
    /// (see --fixed-cap).
    #[arg(long, default_value_t = SiftOptions::default().max_features)]
    pub max_features: usize,
    /// Which keypoints the cap keeps: the largest scales (COLMAP's rule) or the strongest
    /// responses (OpenCV's nfeatures).
    #[arg(long, value_enum, default_value_t = CapOrderArg::LargestScales)]
    pub cap_order: CapOrderArg,
    /// Apply --max-features as it is to every image size.
    #[arg(long)]
    pub fixed_cap: bool,
    /// −1 upsamples 2× first (OpenCV/COLMAP default; default of match/reconstruct); 0 starts at
    /// the input resolution (default of mine: 3.5× faster SIFT on 640-px frames).
    #[arg(long, allow_hyphen_values = true)]
    pub first_octave: Option<i32>,
    /// SIFT DoG contrast threshold (OpenCV units).
    #[arg(long, default_value_t = SiftOptions::default().contrast_threshold)]
    pub contrast_threshold: f64,
    /// SIFT edge threshold.
    #[arg(long, default_value_t = SiftOptions::default().edge_threshold)]
    pub edge_threshold: f64,
    /// Plain L2-normalised SIFT instead of RootSIFT.
    #[arg(long)]
    pub no_root_sift: bool,
    /// Let OpenCV pick its AVX2/FMA kernels for this CPU: ~11 % faster SIFT, but keypoints
    /// (and so every output) then differ between machines.
    #[arg(long)]
    pub native_simd: bool,
    /// Whose code detects and describes on OpenCV's scale space: depthmine's (OpenCV 4.6's
    /// algorithms, ~0.7× the time, the same bits on every CPU), OpenCV's detector with
    /// depthmine's descriptor, or OpenCV's detectAndCompute.
    #[arg(long, value_enum, default_value_t = SiftCodeArg::Depthmine)]
    pub sift_code: SiftCodeArg,
    /// Lowe's ratio test.
    #[arg(long, default_value_t = MatchOptions::default().ratio)]
    pub ratio: f32,
    /// Largest descriptor distance of a match.
    #[arg(long, default_value_t = MatchOptions::default().max_distance)]
    pub max_distance: f32,
    /// Skip the mutual nearest-neighbour check.
    #[arg(long)]
    pub no_mutual: bool,
}

impl FeatureArgs {
    pub fn backend(&self) -> anyhow::Result<Backend> {
        match self.backend {
            Some(BackendArg::Opencv) => Ok(Backend::OpenCv),
            Some(BackendArg::Kornia) => Ok(Backend::Kornia),
            None => Backend::default_available().ok_or_else(|| anyhow::anyhow!("this build has no SIFT backend")),
        }
    }

    pub fn sift_options(&self) -> SiftOptions {
        SiftOptions {
            max_features: self.max_features,
            cap_order: match self.cap_order {
                CapOrderArg::LargestScales => CapOrder::LargestScales,
                CapOrderArg::Strongest => CapOrder::Strongest,
            },
            cap_scales_with_area: !self.fixed_cap,
            first_octave: self.first_octave.unwrap_or(SiftOptions::default().first_octave),
            contrast_threshold: self.contrast_threshold,
            edge_threshold: self.edge_threshold,
            root_sift: !self.no_root_sift,
            portable_simd: !self.native_simd,
            sift_code: match self.sift_code {
                SiftCodeArg::Depthmine => SiftCode::Depthmine,
                SiftCodeArg::OpencvDetector => SiftCode::OpenCvDetector,
                SiftCodeArg::Opencv => SiftCode::OpenCv,
            },
            ..SiftOptions::default()
        }
    }

    /// Features of both images, matched, with these flags.
    pub fn match_images(
        &self,
        image1: &std::path::Path,
        image2: &std::path::Path,
    ) -> anyhow::Result<crate::pair_matching::PairMatches> {
        crate::pair_matching::match_pair(
            image1,
            image2,
            &self.sift_options(),
            &self.match_options(),
            self.backend()?,
        )
    }

    pub fn match_options(&self) -> MatchOptions {
        MatchOptions {
            ratio: self.ratio,
            max_distance: self.max_distance,
            mutual_check: !self.no_mutual,
        }
    }
}
