//! Sparse optical flow on small grey thumbnails: how far the image content moved between two
//! frames, for about a millisecond, so the miner can drop a pair the camera barely
//! moved in before SIFT is spent on its frames. Shi–Tomasi corners (the minimum eigenvalue of
//! the gradient covariance) tracked by pyramidal Lucas–Kanade (Bouguet's formulation) both ways,
//! kept when the round trip returns within a pixel: the measurement `bench/mine/prescreen.py`
//! made with OpenCV's `goodFeaturesToTrack` and `calcOpticalFlowPyrLK`, in plain Rust so that it
//! needs no OpenCV module, gives the same bits on every machine and runs on the thumbnails the
//! miner already has in memory.

use crate::error::FeatureError;

mod lucas_kanade;
mod pyramid;
#[cfg(test)]
mod tests;

use lucas_kanade::{round_trip_holds, track, Scratch};
use pyramid::Level;

/// Options of [`FlowFrame`] and [`sparse_flow`]. Defaults: the miner's pre-screen, chosen on
/// `bench/mine/prescreen.py` (fewer corners spread wider and smaller windows than OpenCV's
/// tracker was first measured with; with these same settings OpenCV's 80th percentile of the
/// track lengths is within 0.05 px of ours on bikes.mp4's pairs, `bench/mine/flow.py`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowOptions {
    /// Frames are tracked on thumbnails about this wide (a box reduction by a whole factor).
    /// Flows are given in pixels at [`FLOW_REFERENCE_WIDTH_PX`] whatever this is. Default 320.
    pub width_px: u32,
    /// At most this many corners per frame, strongest first. Default 50.
    pub max_corners: usize,
    /// A corner's minimum eigenvalue must reach this share of the frame's largest. Default 0.01.
    pub quality_level: f32,
    /// Corners are at least this far apart, thumbnail pixels. Default 20.
    pub min_distance_px: f32,
    /// Half the side of the tracking window, thumbnail pixels (window 2r + 1). Default 5.
    pub window_radius_px: usize,
    /// Pyramid levels above the thumbnail (each half the size). Default 3.
    pub pyramid_levels: usize,
    /// Lucas–Kanade iterations per level at most. Default 10.
    pub max_iterations: usize,
    /// Iterations stop when the update is below this, pixels. Default 0.03.
    pub epsilon_px: f32,
    /// A track is kept when tracking it back lands within this of its corner, thumbnail
    /// pixels. Default 1.
    pub max_round_trip_px: f32,
}

impl Default for FlowOptions {
    fn default() -> Self {
        Self {
            width_px: 320,
            max_corners: 50,
            quality_level: 0.01,
            min_distance_px: 20.0,
            window_radius_px: 5,
            pyramid_levels: 3,
            max_iterations: 10,
            epsilon_px: 0.03,
            max_round_trip_px: 1.0,
        }
    }
}

impl FlowOptions {
    /// Checks that the options can work.
    pub fn validate(&self) -> Result<(), FeatureError> {
        let bad = |what: &str| Err(FeatureError::InvalidOptions(format!("flow: {what}")));
        if self.width_px < 32 {
            return bad("width_px must be at least 32");
        }
        if self.max_corners == 0 || self.window_radius_px == 0 || self.max_iterations == 0 {
            return bad("max_corners, window_radius_px and max_iterations must be positive");
        }
        let positive = [self.min_distance_px, self.epsilon_px, self.max_round_trip_px];
        if positive.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return bad("min_distance_px, epsilon_px and max_round_trip_px must be positive");
        }
        if !(self.quality_level > 0.0 && self.quality_level < 1.0) {
            return bad("quality_level must be in (0, 1)");
        }
        if self.pyramid_levels > 8 {
            return bad("pyramid_levels must be at most 8");
        }
        Ok(())
    }
}

/// Flows are given in pixels of the frame scaled to this width (the unit the pre-screen was
/// measured in, `bench/mine/prescreen.py`).
pub const FLOW_REFERENCE_WIDTH_PX: u32 = 320;

/// A frame prepared for tracking: its thumbnail pyramid and corners. Built once per frame and
/// used by every pair it is in.
pub struct FlowFrame {
    levels: Vec<Level>,
    corners: Vec<[f32; 2]>,
    /// Pixels at [`FLOW_REFERENCE_WIDTH_PX`] per thumbnail pixel.
    to_reference: f32,
}

/// What [`sparse_flow`] found between two frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SparseFlow {
    /// Corners of the first frame.
    pub corners: usize,
    /// Those tracked both ways within the round-trip tolerance.
    pub tracked: usize,
    /// The median displacement of the tracked corners, pixels at [`FLOW_REFERENCE_WIDTH_PX`]
    /// (`None` when none was tracked).
    pub median_px: Option<f32>,
}

impl FlowFrame {
    /// Prepares interleaved 8-bit RGB (`width × height`, rows `stride` bytes apart).
    pub fn from_rgb8(
        width: u32,
        height: u32,
        rgb: &[u8],
        stride: usize,
        options: &FlowOptions,
    ) -> Result<Self, FeatureError> {
        options.validate()?;
        let (w, h) = (width as usize, height as usize);
        if stride < 3 * w || h == 0 || rgb.len() < stride * (h - 1) + 3 * w {
            return Err(FeatureError::BufferSize {
                origin: "flow thumbnail".into(),
                found: rgb.len(),
                expected: stride * h,
            });
        }
        // A whole reduction factor keeps the box filter exact and cheap.
        let factor = ((w as f32 / options.width_px as f32).round() as usize).max(1);
        let (tw, th) = (w / factor, h / factor);
        let min_side = 2 * options.window_radius_px + 4;
        if tw < min_side || th < min_side {
            return Err(FeatureError::TooSmall {
                origin: "flow thumbnail".into(),
                width: tw as u32,
                height: th as u32,
                min: min_side as u32,
            });
        }
        // Channel sums over each box in integers, then one luma per thumbnail pixel (BT.601,
        // as `GrayImage::from_rgb8_strided`).
        let mut pixels = Vec::with_capacity(tw * th);
        let mut sums = vec![[0u32; 3]; tw];
        let norm = 1.0 / (factor * factor) as f32;
        for ty in 0..th {
            sums.iter_mut().for_each(|s| *s = [0; 3]);
            for y in ty * factor..(ty + 1) * factor {
                let row = &rgb[y * stride..y * stride + 3 * tw * factor];
                for (sum, block) in sums.iter_mut().zip(row.chunks_exact(3 * factor)) {
                    for p in block.chunks_exact(3) {
                        sum[0] += u32::from(p[0]);
                        sum[1] += u32::from(p[1]);
                        sum[2] += u32::from(p[2]);
                    }
                }
            }
            pixels.extend(
                sums.iter()
                    .map(|s| (0.299 * s[0] as f32 + 0.587 * s[1] as f32 + 0.114 * s[2] as f32) * norm),
            );
        }
        let mut levels = vec![Level::new(tw, th, pixels)];
        while levels.len() <= options.pyramid_levels {
            let last = &levels[levels.len() - 1];
            if last.width / 2 < min_side || last.height / 2 < min_side {
                break;
            }
            levels.push(last.down());
        }
        let corners = levels[0].corners(options);
        Ok(Self {
            levels,
            corners,
            to_reference: FLOW_REFERENCE_WIDTH_PX as f32 * factor as f32 / w as f32,
        })
    }

    /// The corners found, thumbnail pixels.
    pub fn corners(&self) -> &[[f32; 2]] {
        &self.corners
    }

    /// The thumbnail's size, pixels.
    pub fn size(&self) -> (usize, usize) {
        (self.levels[0].width, self.levels[0].height)
    }

    /// The distance from `p` to `q` (thumbnail pixels), in pixels at [`FLOW_REFERENCE_WIDTH_PX`].
    fn length_px(&self, p: [f32; 2], q: [f32; 2]) -> f32 {
        (q[0] - p[0]).hypot(q[1] - p[1]) * self.to_reference
    }
}

/// The corners of `a` tracked into `b` and back, and the median displacement of those whose
/// round trip lands within `max_round_trip_px` of the corner. Frames of different thumbnail
/// sizes give nothing.
pub fn sparse_flow(a: &FlowFrame, b: &FlowFrame, options: &FlowOptions) -> SparseFlow {
    let moved = track_lengths(a, b, options);
    SparseFlow {
        corners: a.corners.len(),
        tracked: moved.len(),
        median_px: median(moved),
    }
}

/// The displacement of every corner of `a` tracked into `b` and back within the tolerance,
/// pixels at [`FLOW_REFERENCE_WIDTH_PX`], in corner order.
pub fn track_lengths(a: &FlowFrame, b: &FlowFrame, options: &FlowOptions) -> Vec<f32> {
    let mut scratch = Scratch::default();
    forward_tracks(a, b, options, &mut scratch)
        .into_iter()
        .filter(|&(p, q)| round_trip_holds(a, b, p, q, options, &mut scratch))
        .map(|(p, q)| a.length_px(p, q))
        .collect()
}

/// Each corner of `a` with where it was tracked to in `b` (lost ones left out), in corner
/// order; nothing when the thumbnails differ in size.
fn forward_tracks(a: &FlowFrame, b: &FlowFrame, options: &FlowOptions, s: &mut Scratch) -> Vec<([f32; 2], [f32; 2])> {
    if a.size() != b.size() {
        return Vec::new();
    }
    a.corners
        .iter()
        .filter_map(|&p| track(a, b, p, options, s).map(|q| (p, q)))
        .collect()
}

/// The `quantile` of the round-trip-checked track lengths ([`track_lengths`]) by nearest rank:
/// the value at index round((n − 1) · quantile) of the n lengths sorted; `None` without tracks.
pub fn length_quantile(lengths: &[f32], quantile: f32) -> Option<f32> {
    let mut sorted = lengths.to_vec();
    sorted.sort_by(f32::total_cmp);
    let n = sorted.len();
    (n > 0).then(|| sorted[quantile_rank(n, quantile)])
}

fn quantile_rank(n: usize, quantile: f32) -> usize {
    ((n.saturating_sub(1)) as f32 * quantile.clamp(0.0, 1.0)).round() as usize
}

/// A flow found below a threshold ([`flow_below`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowBelow {
    /// The quantile of the track lengths, pixels at [`FLOW_REFERENCE_WIDTH_PX`].
    pub flow_px: f32,
    /// The tracks it was taken over.
    pub tracked: usize,
}

/// Whether the `quantile` of the round-trip-checked track lengths between `a` and `b` is
/// below `threshold_px` (pixels at [`FLOW_REFERENCE_WIDTH_PX`]), decided with as little
/// tracking back as that needs. Exactly `length_quantile(&track_lengths(a, b, …), quantile)`
/// when it is below `threshold_px` (else `None`), but the tracks that moved at least the
/// threshold are checked only until they alone put the quantile above it, and none is when no
/// track moved less: a pair that moved costs about one tracking pass.
pub fn flow_below(
    a: &FlowFrame,
    b: &FlowFrame,
    quantile: f32,
    threshold_px: f32,
    options: &FlowOptions,
) -> Option<FlowBelow> {
    let mut scratch = Scratch::default();
    let (low, high): (Vec<_>, Vec<_>) = forward_tracks(a, b, options, &mut scratch)
        .into_iter()
        .partition(|&(p, q)| a.length_px(p, q) < threshold_px);
    let mut low: Vec<f32> = low
        .into_iter()
        .filter(|&(p, q)| round_trip_holds(a, b, p, q, options, &mut scratch))
        .map(|(p, q)| a.length_px(p, q))
        .collect();
    if low.is_empty() {
        return None;
    }
    // The sorted lengths are the low ones, then the high ones: the quantile is low while its
    // rank is below the low count, and the rank only grows with more tracks.
    let mut high_kept = 0;
    for (p, q) in high {
        if round_trip_holds(a, b, p, q, options, &mut scratch) {
            high_kept += 1;
            if quantile_rank(low.len() + high_kept, quantile) >= low.len() {
                return None;
            }
        }
    }
    let tracked = low.len() + high_kept;
    low.sort_by(f32::total_cmp);
    Some(FlowBelow {
        flow_px: low[quantile_rank(tracked, quantile)],
        tracked,
    })
}

/// The median (mean of the middle two for an even count); `None` when empty.
fn median(mut values: Vec<f32>) -> Option<f32> {
    values.sort_by(f32::total_cmp);
    let n = values.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(values[n / 2]),
        _ => Some(0.5 * (values[n / 2 - 1] + values[n / 2])),
    }
}
