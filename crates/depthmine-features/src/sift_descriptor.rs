//! SIFT descriptors computed by hand on a level of a Gaussian scale space.
//!
//! The algorithm is OpenCV's `calcSIFTDescriptor` (4 × 4 cells × 8 orientations, Gaussian
//! window, trilinear votes, clipped at 0.2 of the norm, scaled to 512 / norm and rounded to
//! 0..=255), written again because OpenCV's costs most of its SIFT time: it tests every
//! pixel of the square around the rotated window and keeps seven buffers of the whole window
//! per keypoint. Here each window row is narrowed to the pixels that can fall inside before
//! anything is computed, the per-pixel work (gradient, angle, weight, bins) runs over short
//! row buffers the compiler vectorises, and the kernel is compiled for AVX2 as well as SSE2
//! and picked at run time. It uses only IEEE additions, multiplications, divisions, square
//! roots and comparisons in a fixed order (no FMA), so every CPU gives the same bits.
//! Against OpenCV's own descriptors on the same keypoints the values differ by at most a few
//! units of 0..255 (its angle and exponential approximations, and FMA where its build uses
//! it): see the tests in `backend::opencv`.

use crate::features::DESCRIPTOR_LEN;

/// Cells per side of the descriptor grid.
const CELLS: usize = 4;
/// Orientation bins per cell.
const BINS: usize = 8;
/// Histogram with a border cell on every side and two wrap-around bins (OpenCV's layout).
const HIST_ROW: usize = BINS + 2;
const HIST_LEN: usize = (CELLS + 2) * (CELLS + 2) * HIST_ROW;
/// The histogram's storage: a masked index (below 512) plus the largest vote offset needs no
/// bounds check.
const HIST_CAPACITY: usize = 512 + (CELLS + 3) * HIST_ROW + 2;
const INDEX_MASK: usize = 511;
const _: () = assert!(HIST_LEN <= INDEX_MASK);
/// Histogram copies a row's samples vote into in turn (see [`scatter`]).
const COPIES: usize = 4;
type Histograms = [[f32; HIST_CAPACITY]; COPIES];
/// Cell width in units of the keypoint's scale.
const CELL_SCALE: f32 = 3.0;
/// Entries are clipped at this share of the norm (Lowe's 0.2).
const MAGNITUDE_CLIP: f32 = 0.2;
/// The clipped vector is scaled to this norm before rounding (OpenCV's `SIFT_INT_DESCR_FCTR`).
const INTEGER_SCALE: f32 = 512.0;
/// A window row's arithmetic runs over its length rounded up to this many samples, the
/// extra ones with zero gradient: rows are 10–40 samples long, and the compiler's loop
/// remainder (up to 7 samples one at a time) otherwise costs as much as the vector body.
pub(crate) const LANES: usize = 8;

/// One level of a Gaussian scale space: row-major intensities (OpenCV's 0..255 scale).
#[derive(Debug, Clone, Copy)]
pub struct ScaleLevel<'a> {
    /// `width × height` intensities.
    pub pixels: &'a [f32],
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
}

impl<'a> ScaleLevel<'a> {
    /// Row `r` (within the level).
    #[inline(always)]
    pub fn row(&self, r: i32) -> &'a [f32] {
        &self.pixels[r as usize * self.width..][..self.width]
    }

    /// The intensity at row `r`, column `c` (within the level).
    #[inline(always)]
    pub fn at(&self, r: i32, c: i32) -> f32 {
        self.pixels[r as usize * self.width + c as usize]
    }
}

/// A keypoint in the pixels of its level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelKeypoint {
    /// Index of its level in the slice given to [`describe`].
    pub level: usize,
    /// Column, level pixels.
    pub x: f32,
    /// Row, level pixels.
    pub y: f32,
    /// Dominant orientation, degrees counter-clockwise in OpenCV's descriptor convention
    /// (`360 − KeyPoint::angle`).
    pub angle_deg: f32,
    /// Scale of the keypoint (half its `size`), level pixels.
    pub scale_px: f32,
}

/// Descriptors of `keypoints`, each on its level of `levels`, 128 values each, row-major
/// into `out`.
///
/// # Panics
/// If `out` does not hold `keypoints.len() × 128` values, a keypoint's level is not in
/// `levels`, or a level's `pixels` is not `width × height` long.
pub fn describe(levels: &[ScaleLevel<'_>], keypoints: &[LevelKeypoint], out: &mut [f32]) {
    check(levels, keypoints, out);
    pulp::Arch::new().dispatch(Describe { levels, keypoints, out });
}

/// The same as [`describe`] on the baseline instruction set only (for tests).
#[cfg(test)]
pub(crate) fn describe_scalar(levels: &[ScaleLevel<'_>], keypoints: &[LevelKeypoint], out: &mut [f32]) {
    use pulp::WithSimd;
    check(levels, keypoints, out);
    Describe { levels, keypoints, out }.with_simd(pulp::Scalar::new());
}

fn check(levels: &[ScaleLevel<'_>], keypoints: &[LevelKeypoint], out: &[f32]) {
    assert_eq!(out.len(), keypoints.len() * DESCRIPTOR_LEN, "descriptor buffer size");
    assert!(
        levels.iter().all(|l| l.pixels.len() == l.width * l.height),
        "level size"
    );
    assert!(keypoints.iter().all(|k| k.level < levels.len()), "keypoint level");
}

struct Describe<'a, 'b> {
    levels: &'b [ScaleLevel<'a>],
    keypoints: &'b [LevelKeypoint],
    out: &'b mut [f32],
}

impl pulp::WithSimd for Describe<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let (mut rows, mut column_weights) = (RowBuffers::new(), Vec::new());
        for (kp, out) in self.keypoints.iter().zip(self.out.chunks_exact_mut(DESCRIPTOR_LEN)) {
            describe_one(self.levels[kp.level], kp, &mut rows, &mut column_weights, out);
        }
    }
}

/// Per-row sample buffers, reused between rows and keypoints (struct of arrays, so each pass
/// over a row is one loop the compiler vectorises).
struct RowBuffers {
    dx: Vec<f32>,
    dy: Vec<f32>,
    r_rot: Vec<f32>,
    c_rot: Vec<f32>,
    /// Window weight of each sample (row factor × column factor).
    weight: Vec<f32>,
    /// Histogram index of the (row, column, orientation) corner below each sample.
    index: Vec<u32>,
    /// The sample's eight trilinear votes.
    votes: [Vec<f32>; 8],
    /// The batch's rows: where each starts in the buffers, and its samples.
    segments: Vec<(usize, usize)>,
    /// Samples in the batch, each row rounded up to [`LANES`].
    batch_len: usize,
}

/// Window rows are gathered into a batch of about this many samples before the votes are
/// computed: a row alone is 10–40 samples (2–5 vectors), too short a loop for the CPU to
/// overlap one vector's square root, division and arctangent with the next.
const BATCH_SAMPLES: usize = 512;

impl RowBuffers {
    fn new() -> Self {
        Self {
            dx: Vec::new(),
            dy: Vec::new(),
            r_rot: Vec::new(),
            c_rot: Vec::new(),
            weight: Vec::new(),
            index: Vec::new(),
            votes: Default::default(),
            segments: Vec::new(),
            batch_len: 0,
        }
    }

    /// Makes room for `len` samples (the contents are overwritten before use).
    fn reserve(&mut self, len: usize) {
        if self.dx.len() < len {
            for v in [
                &mut self.dx,
                &mut self.dy,
                &mut self.r_rot,
                &mut self.c_rot,
                &mut self.weight,
            ] {
                v.resize(len, 0.0);
            }
            self.index.resize(len, 0);
            for v in &mut self.votes {
                v.resize(len, 0.0);
            }
        }
    }
}

/// `360 − angle_deg`, with 360 itself taken as 0: how OpenCV turns a histogram direction into
/// `KeyPoint::angle`, and `KeyPoint::angle` into the descriptor's orientation.
#[inline(always)]
pub(crate) fn opposite_angle_deg(angle_deg: f32) -> f32 {
    let flipped = 360.0 - angle_deg;
    if (flipped - 360.0).abs() < f32::EPSILON {
        0.0
    } else {
        flipped
    }
}

/// Round half to even, as OpenCV's `cvRound`.
pub(crate) fn round_to_i32(v: f32) -> i32 {
    v.round_ties_even() as i32
}

/// The columns `j` of window row `i` for which `lo < j·a + b < hi` may hold, widened by one so
/// the exact test per sample decides at the edges; `None` when none can.
fn narrow(a: f32, b: f32, lo: f32, hi: f32, j_min: i32, j_max: i32) -> Option<(i32, i32)> {
    let (a, b) = (f64::from(a), f64::from(b));
    let (from, to) = if a.abs() < 1e-12 {
        if b > f64::from(lo) - 1e-6 && b < f64::from(hi) + 1e-6 {
            (f64::from(j_min), f64::from(j_max))
        } else {
            return None;
        }
    } else {
        let (p, q) = ((f64::from(lo) - b) / a, (f64::from(hi) - b) / a);
        (p.min(q).floor() - 1.0, p.max(q).ceil() + 1.0)
    };
    let from = (from.max(f64::from(j_min))) as i32;
    let to = (to.min(f64::from(j_max))) as i32;
    (from <= to).then_some((from, to))
}

#[inline(always)]
fn describe_one(
    level: ScaleLevel<'_>,
    kp: &LevelKeypoint,
    rows: &mut RowBuffers,
    column_weights: &mut Vec<f32>,
    out: &mut [f32],
) {
    let (cols, nrows) = (level.width as i32, level.height as i32);
    let (px, py) = (round_to_i32(kp.x), round_to_i32(kp.y));
    let angle_rad = kp.angle_deg * std::f32::consts::PI / 180.0;
    let (mut cos_t, mut sin_t) = (angle_rad.cos(), angle_rad.sin());
    let bins_per_deg = BINS as f32 / 360.0;
    let exp_scale = -1.0 / (CELLS as f32 * CELLS as f32 * 0.5);
    let hist_width = CELL_SCALE * kp.scale_px;
    let radius = round_to_i32(hist_width * std::f32::consts::SQRT_2 * (CELLS + 1) as f32 * 0.5)
        .min((f64::from(cols) * f64::from(cols) + f64::from(nrows) * f64::from(nrows)).sqrt() as i32);
    cos_t /= hist_width;
    sin_t /= hist_width;
    // The window weight exp(−(c_rot² + r_rot²)/8) depends on the distance from the keypoint
    // alone, (i² + j²)/hist_width², so it splits into a row and a column factor.
    let weight_scale = exp_scale / (hist_width * hist_width);
    column_weights.clear();
    column_weights.extend((-radius..=radius).map(|j| exp_neg((j * j) as f32 * weight_scale)));
    column_weights.extend([0.0; LANES]);

    let mut hist: Histograms = [[0f32; HIST_CAPACITY]; COPIES];
    for i in -radius..=radius {
        let r = py + i;
        if r <= 0 || r >= nrows - 1 {
            continue;
        }
        let fi = i as f32;
        // Valid samples have rotated coordinates in (−2.5, 2.5) cells (bins in (−1, 4)).
        let j_min = (-radius).max(1 - px);
        let j_max = radius.min(cols - 2 - px);
        let Some((a0, a1)) = narrow(sin_t, fi * cos_t, -2.5, 2.5, j_min, j_max) else {
            continue;
        };
        let Some((j0, j1)) = narrow(cos_t, -(fi * sin_t), -2.5, 2.5, a0, a1) else {
            continue;
        };
        let len = (j1 - j0 + 1) as usize;
        let padded = len.next_multiple_of(LANES);
        let at = rows.batch_len;
        rows.reserve(at + padded);
        let c0 = (px + j0) as usize;
        // The row segment with one pixel either side, and the rows above and below.
        let here = &level.row(r)[c0 - 1..c0 + len + 1];
        let above = &level.row(r - 1)[c0..c0 + len];
        let below = &level.row(r + 1)[c0..c0 + len];
        gradients_and_coordinates(here, above, below, j0, fi, cos_t, sin_t, rows, at, len, padded);
        let row_weight = exp_neg((i * i) as f32 * weight_scale);
        let column_weight = &column_weights[(j0 + radius) as usize..][..padded];
        for (w, &c) in rows.weight[at..at + padded].iter_mut().zip(column_weight) {
            *w = row_weight * c;
        }
        rows.segments.push((at, len));
        rows.batch_len = at + padded;
        if rows.batch_len >= BATCH_SAMPLES {
            vote_batch(&mut hist, rows, kp.angle_deg, bins_per_deg);
        }
    }
    vote_batch(&mut hist, rows, kp.angle_deg, bins_per_deg);
    let (first, rest) = hist.split_first_mut().expect("at least one histogram");
    for copy in rest.iter() {
        for (a, b) in first.iter_mut().zip(copy) {
            *a += *b;
        }
    }
    finish(first, out);
}

/// Pass 1 over a row, into the batch from `at`: central-difference gradients of its `len`
/// samples (zero up to `padded`) and rotated window coordinates of all `padded`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn gradients_and_coordinates(
    here: &[f32],
    above: &[f32],
    below: &[f32],
    j0: i32,
    fi: f32,
    cos_t: f32,
    sin_t: f32,
    rows: &mut RowBuffers,
    at: usize,
    len: usize,
    padded: usize,
) {
    let (dx, dy) = (&mut rows.dx[at..at + padded], &mut rows.dy[at..at + padded]);
    row_gradients(here, above, below, &mut dx[..len], &mut dy[..len]);
    dx[len..].fill(0.0);
    dy[len..].fill(0.0);
    let (c_rot, r_rot) = (&mut rows.c_rot[at..at + padded], &mut rows.r_rot[at..at + padded]);
    let (i_sin, i_cos) = (fi * sin_t, fi * cos_t);
    for (k, (c, r)) in c_rot.iter_mut().zip(r_rot.iter_mut()).enumerate() {
        let fj = (j0 + k as i32) as f32;
        *c = fj * cos_t - i_sin;
        *r = fj * sin_t + i_cos;
    }
}

/// Central differences along a window row: `dx[k] = here[k + 2] − here[k]` (`here` has one
/// pixel more either side) and `dy[k] = above[k] − below[k]`, for `k < dx.len()`.
#[inline(always)]
pub(crate) fn row_gradients(here: &[f32], above: &[f32], below: &[f32], dx: &mut [f32], dy: &mut [f32]) {
    for (k, d) in dx.iter_mut().enumerate() {
        *d = here[k + 2] - here[k];
    }
    for ((d, a), b) in dy.iter_mut().zip(above).zip(below) {
        *d = a - b;
    }
}

/// Pass 2 over the batch's first `len` samples: each sample's weighted magnitude, bins and
/// eight trilinear votes (samples outside the window vote 0 into cell (0, 0)).
#[inline(always)]
fn votes(rows: &mut RowBuffers, len: usize, angle_deg: f32, bins_per_deg: f32) {
    let [v0, v1, v2, v3, v4, v5, v6, v7] = &mut rows.votes;
    vote_samples(
        [
            &rows.dx[..len],
            &rows.dy[..len],
            &rows.c_rot[..len],
            &rows.r_rot[..len],
            &rows.weight[..len],
        ],
        &mut v0[..len],
        &mut v1[..len],
        &mut v2[..len],
        &mut v3[..len],
        &mut v4[..len],
        &mut v5[..len],
        &mut v6[..len],
        &mut v7[..len],
        &mut rows.index[..len],
        angle_deg,
        bins_per_deg,
    );
}

/// [`votes`] on the buffers as separate slices: as arguments the compiler knows the outputs
/// overlap nothing, so it neither checks for overlap before the vector loop nor reloads an
/// output it has just written.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn vote_samples(
    [dx, dy, c_rot, r_rot, window_weight]: [&[f32]; 5],
    v0: &mut [f32],
    v1: &mut [f32],
    v2: &mut [f32],
    v3: &mut [f32],
    v4: &mut [f32],
    v5: &mut [f32],
    v6: &mut [f32],
    v7: &mut [f32],
    index: &mut [u32],
    angle_deg: f32,
    bins_per_deg: f32,
) {
    let half = (CELLS / 2) as f32;
    let len = index.len();
    for k in 0..len {
        let rbin = (r_rot[k] + half) - 0.5;
        let cbin = (c_rot[k] + half) - 0.5;
        let inside = rbin > -1.0 && rbin < CELLS as f32 && cbin > -1.0 && cbin < CELLS as f32;
        let weight = window_weight[k];
        let magnitude = (dx[k] * dx[k] + dy[k] * dy[k]).sqrt();
        let mag = if inside { magnitude * weight } else { 0.0 };
        let rbin = if inside { rbin } else { 0.0 };
        let cbin = if inside { cbin } else { 0.0 };
        let obin = (fast_atan2_deg(dy[k], dx[k]) - angle_deg) * bins_per_deg;
        // Whole-number floats throughout: `floor` is one instruction with SSE4.1, and a
        // saturating float-to-int cast per bin would cost more than the bin.
        let (r0, c0, o0) = (rbin.floor(), cbin.floor(), obin.floor());
        let (rf, cf, of) = (rbin - r0, cbin - c0, obin - o0);
        let o0 = if o0 < 0.0 { o0 + BINS as f32 } else { o0 };
        let o0 = if o0 >= BINS as f32 { o0 - BINS as f32 } else { o0 };
        let v_r1 = mag * rf;
        let v_r0 = mag - v_r1;
        let v_rc11 = v_r1 * cf;
        let v_rc10 = v_r1 - v_rc11;
        let v_rc01 = v_r0 * cf;
        let v_rc00 = v_r0 - v_rc01;
        v7[k] = v_rc11 * of;
        v6[k] = v_rc11 - v7[k];
        v5[k] = v_rc10 * of;
        v4[k] = v_rc10 - v5[k];
        v3[k] = v_rc01 * of;
        v2[k] = v_rc01 - v3[k];
        v1[k] = v_rc00 * of;
        v0[k] = v_rc00 - v1[k];
        index[k] = small_whole_to_u32(((r0 + 1.0) * (CELLS as f32 + 2.0) + c0 + 1.0) * HIST_ROW as f32 + o0);
    }
}

/// Pass 3 over one row of the batch (`len` samples from `from`): the votes into the histogram
/// copies, sample `k` into copy `k % COPIES` in sample order. Neighbouring samples mostly vote
/// into the same bins, so one histogram would chain every add on the previous one through
/// memory; the copies are summed at the end of [`describe_one`], in a fixed order.
#[inline(always)]
fn scatter(hist: &mut Histograms, rows: &RowBuffers, from: usize, len: usize) {
    const ROW_STEP: usize = (CELLS + 2) * HIST_ROW;
    const MASK: usize = INDEX_MASK;
    let r = from..from + len;
    let [v0, v1, v2, v3, v4, v5, v6, v7] = &rows.votes;
    let (v0, v1, v2, v3) = (&v0[r.clone()], &v1[r.clone()], &v2[r.clone()], &v3[r.clone()]);
    let (v4, v5, v6, v7) = (&v4[r.clone()], &v5[r.clone()], &v6[r.clone()], &v7[r.clone()]);
    for (k, &at) in rows.index[r].iter().enumerate() {
        let at = at as usize & MASK;
        let hist = &mut hist[k % COPIES];
        hist[at] += v0[k];
        hist[at + 1] += v1[k];
        hist[at + HIST_ROW] += v2[k];
        hist[at + HIST_ROW + 1] += v3[k];
        hist[at + ROW_STEP] += v4[k];
        hist[at + ROW_STEP + 1] += v5[k];
        hist[at + ROW_STEP + HIST_ROW] += v6[k];
        hist[at + ROW_STEP + HIST_ROW + 1] += v7[k];
    }
}

/// Passes 2 and 3 over the rows gathered so far, which then leave the batch. Each row is
/// scattered on its own, its sample `k` into copy `k % COPIES`, as if it had been alone.
#[inline(always)]
fn vote_batch(hist: &mut Histograms, rows: &mut RowBuffers, angle_deg: f32, bins_per_deg: f32) {
    let len = rows.batch_len;
    votes(rows, len, angle_deg, bins_per_deg);
    for &(from, len) in &rows.segments {
        scatter(hist, rows, from, len);
    }
    rows.segments.clear();
    rows.batch_len = 0;
}

/// Folds the wrap-around bins, clips at 0.2 of the norm and scales to integers 0..=255.
#[inline(always)]
fn finish(hist: &mut [f32], out: &mut [f32]) {
    for i in 0..CELLS {
        for j in 0..CELLS {
            let at = ((i + 1) * (CELLS + 2) + (j + 1)) * HIST_ROW;
            hist[at] += hist[at + BINS];
            hist[at + 1] += hist[at + BINS + 1];
            out[(i * CELLS + j) * BINS..][..BINS].copy_from_slice(&hist[at..at + BINS]);
        }
    }
    let norm2: f32 = out.iter().map(|v| v * v).sum();
    let clip = norm2.sqrt() * MAGNITUDE_CLIP;
    let mut clipped2 = 0f32;
    for v in out.iter_mut() {
        *v = v.min(clip);
        clipped2 += *v * *v;
    }
    let scale = INTEGER_SCALE / clipped2.sqrt().max(f32::EPSILON);
    for v in out.iter_mut() {
        *v = (*v * scale).round_ties_even().clamp(0.0, 255.0);
    }
}

/// A whole number in [0, 2²³) as an integer, by the bits of `v + 2²³` (its mantissa is then
/// `v`): Rust's saturating float-to-int cast costs several instructions per lane.
#[inline(always)]
pub(crate) fn small_whole_to_u32(v: f32) -> u32 {
    const TWO_23: f32 = 8_388_608.0;
    (v + TWO_23).to_bits() - TWO_23.to_bits()
}

/// OpenCV's `fastAtan2` (its polynomial, < 0.01° error): the angle of (x, y) in degrees, [0, 360).
#[inline(always)]
pub(crate) fn fast_atan2_deg(y: f32, x: f32) -> f32 {
    const DEG: f32 = 180.0 / std::f32::consts::PI;
    const P1: f32 = 0.999_787_84 * DEG;
    const P3: f32 = -0.325_808_4 * DEG;
    const P5: f32 = 0.155_578_65 * DEG;
    const P7: f32 = -0.044_326_556 * DEG;
    let (ax, ay) = (x.abs(), y.abs());
    let c = ax.min(ay) / (ax.max(ay) + f64::EPSILON as f32);
    let c2 = c * c;
    let a = (((P7 * c2 + P5) * c2 + P3) * c2 + P1) * c;
    let a = if ax >= ay { a } else { 90.0 - a };
    let a = if x < 0.0 { 180.0 - a } else { a };
    if y < 0.0 {
        360.0 - a
    } else {
        a
    }
}

/// eˣ for x in [−88, 0] to ~1 ulp (Cephes' `expf` polynomial), without a library call.
#[inline(always)]
pub(crate) fn exp_neg(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.max(-87.0);
    let nf = (x * LOG2E + 0.5).floor();
    let f = (x - nf * LN2_HI) - nf * LN2_LO;
    let mut p = 1.987_569_1e-4f32;
    p = p * f + 1.398_199_9e-3;
    p = p * f + 8.333_452e-3;
    p = p * f + 4.166_579_6e-2;
    p = p * f + 0.166_666_65;
    p = p * f + 0.5;
    let y = (p * f * f + f) + 1.0;
    y * f32::from_bits(small_whole_to_u32(nf + 127.0) << 23)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A seeded uniform number in [0, 1) (xorshift64).
    pub(crate) fn xorshift(state: &mut u64) -> f32 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 40) as f32 / (1u64 << 24) as f32
    }

    /// A smooth random texture in 0..255 (sums of a few plane waves plus noise).
    fn texture(width: usize, height: usize, seed: u64) -> Vec<f32> {
        let mut s = seed | 1;
        let waves: Vec<(f32, f32, f32)> = (0..6)
            .map(|_| {
                (
                    xorshift(&mut s) * 0.5 - 0.25,
                    xorshift(&mut s) * 0.5 - 0.25,
                    xorshift(&mut s) * 6.0,
                )
            })
            .collect();
        (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| {
                let v: f32 = waves
                    .iter()
                    .map(|&(a, b, p)| (a * x as f32 + b * y as f32 + p).sin())
                    .sum();
                128.0 + 18.0 * v
            })
            .zip((0..).map(move |k| ((k * 2_654_435_761u64) >> 7 & 15) as f32))
            .map(|(v, n)| v + n)
            .collect()
    }

    /// OpenCV's `calcSIFTDescriptor` transcribed literally (every window pixel tested, libm's
    /// atan2 and exp): the reference the fast kernel must agree with.
    fn reference(level: ScaleLevel<'_>, kp: &LevelKeypoint) -> Vec<f32> {
        let (cols, rows) = (level.width as i32, level.height as i32);
        let (px, py) = (round_to_i32(kp.x), round_to_i32(kp.y));
        let ori = kp.angle_deg;
        let (mut cos_t, mut sin_t) = ((ori.to_radians()).cos(), (ori.to_radians()).sin());
        let hist_width = 3.0 * kp.scale_px;
        let radius = round_to_i32(hist_width * std::f32::consts::SQRT_2 * 5.0 * 0.5);
        cos_t /= hist_width;
        sin_t /= hist_width;
        let mut hist = [0f32; HIST_LEN];
        let at = |r: i32, c: i32| level.at(r, c);
        for i in -radius..=radius {
            for j in -radius..=radius {
                let c_rot = j as f32 * cos_t - i as f32 * sin_t;
                let r_rot = j as f32 * sin_t + i as f32 * cos_t;
                let rbin = r_rot + 1.5;
                let cbin = c_rot + 1.5;
                let (r, c) = (py + i, px + j);
                if rbin > -1.0
                    && rbin < 4.0
                    && cbin > -1.0
                    && cbin < 4.0
                    && r > 0
                    && r < rows - 1
                    && c > 0
                    && c < cols - 1
                {
                    let dx = at(r, c + 1) - at(r, c - 1);
                    let dy = at(r - 1, c) - at(r + 1, c);
                    let angle = dy.atan2(dx).to_degrees().rem_euclid(360.0);
                    let mag = (dx * dx + dy * dy).sqrt() * ((c_rot * c_rot + r_rot * r_rot) * -0.125).exp();
                    let obin = (angle - ori) * (8.0 / 360.0);
                    let (r0, c0, o0) = (rbin.floor() as i32, cbin.floor() as i32, obin.floor() as i32);
                    let (rf, cf, of) = (rbin - r0 as f32, cbin - c0 as f32, obin - o0 as f32);
                    let o0 = o0.rem_euclid(8);
                    for (dr, wr) in [(0, 1.0 - rf), (1, rf)] {
                        for (dc, wc) in [(0, 1.0 - cf), (1, cf)] {
                            for (d_o, wo) in [(0, 1.0 - of), (1, of)] {
                                let idx = ((r0 + 1 + dr) * 6 + c0 + 1 + dc) * 10 + o0 + d_o;
                                hist[idx as usize] += mag * wr * wc * wo;
                            }
                        }
                    }
                }
            }
        }
        let mut out = vec![0f32; DESCRIPTOR_LEN];
        finish(&mut hist, &mut out);
        out
    }

    fn keypoints(width: usize, height: usize, n: usize, seed: u64) -> Vec<LevelKeypoint> {
        let mut s = seed | 1;
        (0..n)
            .map(|_| LevelKeypoint {
                level: 0,
                // Some near and past the border, where windows are cut.
                x: xorshift(&mut s) * (width as f32 + 20.0) - 10.0,
                y: xorshift(&mut s) * (height as f32 + 20.0) - 10.0,
                angle_deg: xorshift(&mut s) * 360.0,
                scale_px: 1.6 + xorshift(&mut s) * 4.0,
            })
            .collect()
    }

    fn level_of(pixels: &[f32], width: usize, height: usize) -> ScaleLevel<'_> {
        ScaleLevel { pixels, width, height }
    }

    #[test]
    fn matches_a_literal_transcription_of_opencv_to_a_unit_or_two() {
        let (w, h) = (120, 90);
        let pixels = texture(w, h, 7);
        let level = level_of(&pixels, w, h);
        let kps = keypoints(w, h, 60, 3);
        let mut fast = vec![0f32; kps.len() * DESCRIPTOR_LEN];
        describe(&[level], &kps, &mut fast);
        let mut worst = 0f32;
        let mut total_diff = 0f32;
        for (kp, got) in kps.iter().zip(fast.chunks_exact(DESCRIPTOR_LEN)) {
            let want = reference(level, kp);
            let norm: f32 = want.iter().map(|v| v * v).sum::<f32>().sqrt();
            assert!(norm > 100.0, "a textured window gives a real descriptor: {norm}");
            for (g, w) in got.iter().zip(&want) {
                worst = worst.max((g - w).abs());
                total_diff += (g - w).abs();
            }
        }
        // The polynomial angle is off by < 0.01°, so a vote near a bin edge moves a little.
        assert!(worst <= 3.0, "largest difference {worst}");
        let mean = total_diff / fast.len() as f32;
        assert!(mean < 0.1, "mean difference {mean}");
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let (w, h) = (97, 64);
        let pixels = texture(w, h, 11);
        let level = level_of(&pixels, w, h);
        let kps = keypoints(w, h, 40, 5);
        let mut dispatched = vec![0f32; kps.len() * DESCRIPTOR_LEN];
        let mut scalar = vec![1f32; kps.len() * DESCRIPTOR_LEN];
        describe(&[level], &kps, &mut dispatched);
        describe_scalar(&[level], &kps, &mut scalar);
        assert!(dispatched.iter().zip(&scalar).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn turning_the_image_and_the_keypoint_together_keeps_the_descriptor() {
        // A quarter turn maps pixels exactly, so the descriptor must survive it up to the
        // rounding of bin positions.
        let (w, h) = (80, 80);
        let pixels = texture(w, h, 13);
        // Rotated 90° counter-clockwise: new(x, y) = old(w − 1 − y, x).
        let turned: Vec<f32> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| pixels[x * w + (w - 1 - y)])
            .collect();
        let kp = LevelKeypoint {
            level: 0,
            x: 37.0,
            y: 42.0,
            angle_deg: 20.0,
            scale_px: 3.0,
        };
        // The point (37, 42) lands at (42, w − 1 − 37); a direction turns by 90° (y down).
        let kp_turned = LevelKeypoint {
            level: 0,
            x: 42.0,
            y: (w - 1) as f32 - 37.0,
            angle_deg: 110.0,
            scale_px: 3.0,
        };
        let mut a = vec![0f32; DESCRIPTOR_LEN];
        let mut b = vec![0f32; DESCRIPTOR_LEN];
        describe(&[level_of(&pixels, w, h)], &[kp], &mut a);
        describe(&[level_of(&turned, w, h)], &[kp_turned], &mut b);
        let dot: f32 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        let na: f32 = a.iter().map(|x| x * x).sum::<f32>().sqrt();
        let nb: f32 = b.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!(dot / (na * nb) > 0.99, "cosine {}", dot / (na * nb));
        // And a different keypoint is far from it.
        let other = LevelKeypoint {
            level: 0,
            x: 20.0,
            y: 25.0,
            angle_deg: 20.0,
            scale_px: 3.0,
        };
        let mut c = vec![0f32; DESCRIPTOR_LEN];
        describe(&[level_of(&pixels, w, h)], &[other], &mut c);
        let dot_c: f32 = a.iter().zip(&c).map(|(x, y)| x * y).sum();
        let nc: f32 = c.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!(dot_c / (na * nc) < 0.9, "cosine to another point {}", dot_c / (na * nc));
    }

    #[test]
    fn the_fast_exponential_and_angle_are_accurate() {
        for k in 0..2000 {
            let x = -(k as f32) * 0.01;
            let (got, want) = (exp_neg(x), x.exp());
            assert!((got - want).abs() <= want * 3e-7, "exp({x}) = {got}, not {want}");
        }
        for k in 0..3600 {
            let t = (k as f32 / 10.0).to_radians();
            let (y, x) = (t.sin() * 5.0, t.cos() * 5.0);
            let got = fast_atan2_deg(y, x);
            let want = y.atan2(x).to_degrees().rem_euclid(360.0);
            let diff = (got - want).abs().min(360.0 - (got - want).abs());
            assert!(diff < 0.02, "atan2 at {}°: {got} vs {want}", k as f32 / 10.0);
        }
        assert_eq!(fast_atan2_deg(0.0, 0.0), 0.0);
    }
}
