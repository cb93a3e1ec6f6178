//! Why a two-view reconstruction was not made: bad input (an error of the caller) or a
//! rejection (a well-formed pair that yields no reconstruction, counted by the miner). The
//! fundamental-matrix stage reports through the same types.

/// Input that no reconstruction can be attempted on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    #[error("image size {width}×{height} is empty")]
    EmptyImage { width: u32, height: u32 },
    #[error("match {index} has a non-finite coordinate")]
    NonFinite { index: usize },
    #[error("match {index} ({x:.1}, {y:.1}) lies more than 2 px outside the {width}×{height} image {image}")]
    OutsideImage {
        index: usize,
        image: u8,
        x: f64,
        y: f64,
        width: u32,
        height: u32,
    },
    #[error("invalid options: {0}")]
    InvalidOptions(&'static str),
}

/// A well-formed input that yields no reconstruction; counted, never hidden.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Rejection {
    #[error("too few matches: {found}, at least {required} needed")]
    TooFewMatches { found: usize, required: usize },
    #[error("RANSAC found no fundamental matrix in {trials} trials")]
    RansacFailed { trials: usize },
    #[error("too few inliers: {found}, at least {required} needed")]
    TooFewInliers { found: usize, required: usize },
    #[error("{outliers} of {total} matches are outliers (strict policy)")]
    OutliersPresent { outliers: usize, total: usize },
    #[error("the focal search found no valid essential matrix")]
    FocalSearchFailed,
    #[error("only {found} points in front of both cameras, at least {required} needed")]
    PointsBehindCameras { found: usize, required: usize },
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

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TwoViewError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error("rejected: {0}")]
    Rejected(#[from] Rejection),
}
