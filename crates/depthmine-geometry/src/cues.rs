//! The geometric cues QANet reads (paper §3.2, DESIGN.md §4). The network
//! sees no pixel values: only where the matches are, how well they fit F,
//! how wide the triangulation angles are, and the focal length and mean
//! reprojection error of the whole reconstruction.

use serde::{Deserialize, Serialize};

use crate::types::ImageSize;

/// Number of per-point cues.
pub const POINT_CUE_DIM: usize = 6;
/// Number of per-reconstruction cues.
pub const RECONSTRUCTION_CUE_DIM: usize = 2;

/// Cues of one reconstructed point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PointCues {
    /// x1, y1, x2, y2 normalised to [−1, 1]: (x − cx)/(w/2), (y − cy)/(h/2).
    pub x1: f64,
    pub y1: f64,
    pub x2: f64,
    pub y2: f64,
    /// Sampson distance under the final F, px.
    pub sampson_px: f64,
    /// Triangulation angle, radians.
    pub tri_angle_rad: f64,
}

impl PointCues {
    /// Normalises pixel coordinates by the image's half size around its centre.
    pub fn new(size: ImageSize, pixel1: [f64; 2], pixel2: [f64; 2], sampson_px: f64, tri_angle_rad: f64) -> Self {
        let pp = size.principal_point();
        let hw = f64::from(size.width) / 2.0;
        let hh = f64::from(size.height) / 2.0;
        Self {
            x1: (pixel1[0] - pp.x) / hw,
            y1: (pixel1[1] - pp.y) / hh,
            x2: (pixel2[0] - pp.x) / hw,
            y2: (pixel2[1] - pp.y) / hh,
            sampson_px,
            tri_angle_rad,
        }
    }

    pub fn to_array(&self) -> [f64; POINT_CUE_DIM] {
        [self.x1, self.y1, self.x2, self.y2, self.sampson_px, self.tri_angle_rad]
    }
}

/// Cues of a whole reconstruction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReconstructionCues {
    /// Focal length divided by the image width.
    pub focal_over_width: f64,
    /// Mean reprojection error over both views, px.
    pub mean_reproj_error_px: f64,
}

impl ReconstructionCues {
    pub fn to_array(&self) -> [f64; RECONSTRUCTION_CUE_DIM] {
        [self.focal_over_width, self.mean_reproj_error_px]
    }
}
