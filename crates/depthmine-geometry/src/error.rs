//! Why a two-view reconstruction was not made: bad input (an error of the caller) or a
//! rejection (a well-formed pair that yields no reconstruction, counted by the miner). The
//! fundamental-matrix stage reports through the same types.

/// Input that no reconstruction can be attempted on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// The image size is zero.
    #[error("image size {width}×{height} is empty")]
    EmptyImage {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// A match has a NaN or infinite coordinate.
    #[error("match {index} has a non-finite coordinate")]
    NonFinite {
        /// Index of the first such match.
        index: usize,
    },
    /// A match lies more than 2 px outside its image.
    #[error("match {index} ({x:.1}, {y:.1}) lies more than 2 px outside the {width}×{height} image {image}")]
    OutsideImage {
        /// Index of the match.
        index: usize,
        /// Which image (1 or 2).
        image: u8,
        /// x, pixels.
        x: f64,
        /// y, pixels.
        y: f64,
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
    },
    /// Options that cannot work (the text says which).
    #[error("invalid options: {0}")]
    InvalidOptions(&'static str),
}

/// A well-formed input that yields no reconstruction; counted, never hidden.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Rejection {
    /// Fewer matches than the fundamental matrix needs.
    #[error("too few matches: {found}, at least {required} needed")]
    TooFewMatches {
        /// How many there are.
        found: usize,
        /// How many are needed.
        required: usize,
    },
    /// RANSAC found no fundamental matrix.
    #[error("RANSAC found no fundamental matrix in {trials} trials")]
    RansacFailed {
        /// RANSAC trials run.
        trials: usize,
    },
    /// Fewer inliers than `min_inliers`.
    #[error("too few inliers: {found}, at least {required} needed")]
    TooFewInliers {
        /// How many there are.
        found: usize,
        /// How many are needed.
        required: usize,
    },
    /// The strict policy saw outliers.
    #[error("{outliers} of {total} matches are outliers (strict policy)")]
    OutliersPresent {
        /// Matches that are outliers.
        outliers: usize,
        /// All matches.
        total: usize,
    },
    /// No focal length gave a valid essential matrix.
    #[error("the focal search found no valid essential matrix")]
    FocalSearchFailed,
    /// Too few points in front of both cameras.
    #[error("only {found} points in front of both cameras, at least {required} needed")]
    PointsBehindCameras {
        /// How many there are.
        found: usize,
        /// How many are needed.
        required: usize,
    },
}

impl Rejection {
    /// A stable machine-readable name, for counting rejections per reason.
    pub fn code(&self) -> &'static str {
        match self {
            Self::TooFewMatches { .. } => "too_few_matches",
            Self::RansacFailed { .. } => "ransac_failed",
            Self::TooFewInliers { .. } => "too_few_inliers",
            Self::OutliersPresent { .. } => "outliers_present",
            Self::FocalSearchFailed => "focal_search_failed",
            Self::PointsBehindCameras { .. } => "points_behind_cameras",
        }
    }
}

/// Why `reconstruct_two_view` returned no reconstruction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TwoViewError {
    /// The input was invalid (the caller's error).
    #[error(transparent)]
    Input(#[from] InputError),
    /// A valid input that yields no reconstruction.
    #[error("rejected: {0}")]
    Rejected(#[from] Rejection),
}
