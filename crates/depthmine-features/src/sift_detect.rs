//! SIFT keypoint detection on a Gaussian scale space, written again after OpenCV 4.6's
//! `findScaleSpaceExtrema`, `adjustLocalExtrema` and `calcOrientationHist` (float pyramid):
//! DoG extrema over 26 neighbours, up to five Newton steps to the sub-pixel extremum, the
//! contrast and edge tests, and a 36-bin orientation histogram with a peak per dominant
//! direction. Its reason to exist is the scale space: OpenCV's `detect` builds one that its
//! caller cannot reach, and the descriptor kernel (`sift_descriptor`) needs it too, so
//! detecting here lets one pyramid serve both. The arithmetic follows OpenCV's in order and
//! in precision (no FMA, like OpenCV's portable build), so keypoints match OpenCV's except
//! where its table-driven `exp` and the polynomial here differ in the last bit of an
//! orientation weight.

use rayon::prelude::*;

use crate::sift_descriptor::{
    exp_neg, fast_atan2_deg, opposite_angle_deg, round_to_i32, row_gradients, small_whole_to_u32, ScaleLevel, LANES,
};

/// Pixels at the border of each DoG level where no extremum is looked for.
const BORDER: i32 = 5;
/// Newton steps before an extremum that keeps moving is given up.
const MAX_STEPS: usize = 5;
/// Orientation histogram bins.
const ORI_BINS: usize = 36;
/// The orientation window's Gaussian σ in units of the keypoint scale.
const ORI_SIGMA_FACTOR: f32 = 1.5;
/// The orientation window's radius in units of the keypoint scale (3σ).
const ORI_RADIUS: f32 = 3.0 * ORI_SIGMA_FACTOR;
/// A histogram peak this close to the highest gives a keypoint of its own.
const ORI_PEAK_RATIO: f32 = 0.8;
/// Rows per parallel task of the extremum scan.
const ROWS_PER_TASK: usize = 16;

/// Detection parameters (`cv::SIFT::create`'s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectParams {
    /// Layers per octave.
    pub octave_layers: usize,
    /// DoG contrast threshold (OpenCV's units).
    pub contrast_threshold: f32,
    /// Principal-curvature ratio threshold.
    pub edge_threshold: f32,
    /// σ of the base level.
    pub sigma: f32,
}

/// A keypoint as OpenCV's `KeyPoint` holds it after `detect` with the input doubled first:
/// position and size in input pixels, `octave` packed as OpenCV packs it (octave −1 is the
/// doubled image).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectedKeypoint {
    /// Column, input pixels.
    pub x: f32,
    /// Row, input pixels.
    pub y: f32,
    /// Diameter, input pixels.
    pub size: f32,
    /// Orientation, degrees, OpenCV's convention (`360 − direction`).
    pub angle: f32,
    /// |DoG| at the refined extremum.
    pub response: f32,
    /// OpenCV's packed octave: octave in the low byte, layer in the next, the scale offset above.
    pub octave: i32,
}

/// The difference of each pair of neighbouring levels, `layers + 2` per octave.
pub fn difference_of_gaussians(gauss: &[ScaleLevel<'_>], octave_layers: usize) -> Vec<Vec<f32>> {
    let per = octave_layers + 3;
    let octaves = gauss.len() / per;
    (0..octaves)
        .flat_map(|o| (0..per - 1).map(move |i| (o * per + i, o * per + i + 1)))
        .map(|(a, b)| {
            gauss[b]
                .pixels
                .iter()
                .zip(gauss[a].pixels)
                .map(|(hi, lo)| hi - lo)
                .collect()
        })
        .collect()
}

/// Keypoints of the scale space `gauss` (octave-major, `layers + 3` levels per octave, the
/// first octave the doubled input), as OpenCV's `detect` lists them once duplicates are gone
/// (sorted as its `KeyPointsFilter::removeDuplicatedSorted` sorts).
pub fn detect(gauss: &[ScaleLevel<'_>], params: &DetectParams) -> Vec<DetectedKeypoint> {
    let layers = params.octave_layers;
    let dog_pixels = difference_of_gaussians(gauss, layers);
    let per_dog = layers + 2;
    let dog: Vec<ScaleLevel<'_>> = dog_pixels
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let g = gauss[(k / per_dog) * (layers + 3)];
            ScaleLevel {
                pixels: p,
                width: g.width,
                height: g.height,
            }
        })
        .collect();
    let octaves = dog.len() / per_dog;
    // OpenCV's integer pre-threshold: floor(0.5 · contrast / layers · 255).
    let threshold = (0.5 * f64::from(params.contrast_threshold) / layers as f64 * 255.0).floor() as f32;
    let mut tasks = Vec::new();
    for o in 0..octaves {
        for layer in 1..=layers {
            let rows = dog[o * per_dog + layer].height as i32;
            let mut r = BORDER;
            while r < rows - BORDER {
                let end = (r + ROWS_PER_TASK as i32).min(rows - BORDER);
                tasks.push((o, layer, r, end));
                r = end;
            }
        }
    }
    let mut found: Vec<DetectedKeypoint> = tasks
        .par_iter()
        .flat_map_iter(|&(o, layer, r0, r1)| {
            // One candidate buffer per task, reused from row to row.
            let (mut out, mut candidates) = (Vec::new(), Vec::new());
            for r in r0..r1 {
                scan_row(gauss, &dog, o, layer, r, threshold, params, &mut candidates, &mut out);
            }
            out
        })
        .collect();
    // OpenCV's removeDuplicatedSorted: sort by x, y, size (descending), angle, response
    // (descending), octave (descending); drop those equal to the last kept in x, y, size, angle.
    found.sort_by(|a, b| {
        a.x.total_cmp(&b.x)
            .then(a.y.total_cmp(&b.y))
            .then(b.size.total_cmp(&a.size))
            .then(a.angle.total_cmp(&b.angle))
            .then(b.response.total_cmp(&a.response))
            .then(b.octave.cmp(&a.octave))
    });
    found.dedup_by(|next, kept| {
        next.x == kept.x && next.y == kept.y && next.size == kept.size && next.angle == kept.angle
    });
    found
}

/// The extrema of DoG row `r` of octave `o`, layer `layer`, refined and oriented into `out`
/// (`candidates` is a buffer; what it holds on entry is discarded).
#[allow(clippy::too_many_arguments)]
fn scan_row<'a>(
    gauss: &[ScaleLevel<'_>],
    dog: &[ScaleLevel<'a>],
    o: usize,
    layer: usize,
    r: i32,
    threshold: f32,
    params: &DetectParams,
    candidates: &mut Vec<u32>,
    out: &mut Vec<DetectedKeypoint>,
) {
    let per_dog = params.octave_layers + 2;
    let idx = o * per_dog + layer;
    let (prev, cur, next) = (dog[idx - 1], dog[idx], dog[idx + 1]);
    let w = cur.width;
    let rows3 = |l: ScaleLevel<'a>| [l.row(r - 1), l.row(r), l.row(r + 1)];
    let (p, c, n) = (rows3(prev), rows3(cur), rows3(next));
    // Same layer first: most pixels fail on their own neighbours.
    let is_extremum = |x: usize, v: f32| {
        let beats = |u: f32| if v > 0.0 { v >= u } else { v <= u };
        let row3 = |row: &[f32]| beats(row[x - 1]) && beats(row[x]) && beats(row[x + 1]);
        beats(c[1][x - 1])
            && beats(c[1][x + 1])
            && [c[0], c[2], n[0], n[1], n[2], p[0], p[1], p[2]].into_iter().all(row3)
    };
    let border = BORDER as usize;
    candidates.clear();
    same_layer_candidates(c, border, w - border, threshold, candidates);
    for &x in candidates.iter() {
        let x = x as usize;
        if !is_extremum(x, c[1][x]) {
            continue;
        }
        let Some(kp) = refine(dog, o, layer, r, x as i32, params) else {
            continue;
        };
        orient(gauss, &kp, params, out);
    }
}

/// The columns in `from..to` of the middle row of `rows` whose value passes the threshold and
/// is an extremum of its eight neighbours in the same layer: a branch-free pass over the row
/// (vectorised, AVX2 where the CPU has it), since a compare-and-branch per pixel is a coin
/// flip the branch predictor keeps losing. Only these get the full 26-neighbour test.
fn same_layer_candidates(rows: [&[f32]; 3], from: usize, to: usize, threshold: f32, out: &mut Vec<u32>) {
    pulp::Arch::new().dispatch(SameLayer {
        rows,
        from,
        to,
        threshold,
        out,
    });
}

/// Pixels of a row flagged at a time by [`same_layer_candidates`].
const FLAG_CHUNK: usize = 256;

struct SameLayer<'a, 'b> {
    rows: [&'a [f32]; 3],
    from: usize,
    to: usize,
    threshold: f32,
    out: &'b mut Vec<u32>,
}

impl pulp::WithSimd for SameLayer<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self {
            rows: [above, here, below],
            from,
            to,
            threshold,
            out,
        } = self;
        if to <= from {
            return;
        }
        let max = |a: f32, b: f32| if a > b { a } else { b };
        let min = |a: f32, b: f32| if a < b { a } else { b };
        // The flags of a stretch of the row on the stack, not a vector per row.
        let mut flags = [0u8; FLAG_CHUNK];
        let mut start = from;
        while start < to {
            let end = (start + FLAG_CHUNK).min(to);
            let flags = &mut flags[..end - start];
            for (k, flag) in flags.iter_mut().enumerate() {
                let x = start + k;
                let v = here[x];
                let (a0, a1, a2) = (above[x - 1], above[x], above[x + 1]);
                let (b0, b1, b2) = (below[x - 1], below[x], below[x + 1]);
                let (h0, h2) = (here[x - 1], here[x + 1]);
                let hi = max(max(max(a0, a1), max(a2, h0)), max(max(h2, b0), max(b1, b2)));
                let lo = min(min(min(a0, a1), min(a2, h0)), min(min(h2, b0), min(b1, b2)));
                let keep = (v > threshold && v >= hi) | (v < -threshold && v <= lo);
                *flag = u8::from(keep);
            }
            out.extend(
                flags
                    .iter()
                    .enumerate()
                    .filter(|(_, &f)| f != 0)
                    .map(|(k, _)| (start + k) as u32),
            );
            start = end;
        }
    }
}

/// A refined extremum before orientation: OpenCV's `KeyPoint` as `adjustLocalExtrema` leaves it
/// (doubled-image pixels), with where it settled.
struct Refined {
    x: f32,
    y: f32,
    size: f32,
    response: f32,
    octave: i32,
    o: usize,
    layer: usize,
    r: i32,
    c: i32,
}

/// DoG derivatives at (r, c) of level `idx` and its neighbours below and above, in OpenCV's units
/// (intensities / 255) and order of operations.
struct Derivatives {
    /// ∂/∂x, ∂/∂y, ∂/∂σ.
    gradient: [f32; 3],
    dxx: f32,
    dyy: f32,
    dss: f32,
    dxy: f32,
    dxs: f32,
    dys: f32,
}

fn derivatives(dog: &[ScaleLevel<'_>], idx: usize, r: i32, c: i32) -> Derivatives {
    let (img, prev, next) = (dog[idx], dog[idx - 1], dog[idx + 1]);
    let img_scale = 1.0f32 / 255.0;
    let deriv_scale = img_scale * 0.5;
    let second_deriv_scale = img_scale;
    let cross_deriv_scale = img_scale * 0.25;
    let at = |l: ScaleLevel<'_>, rr: i32, cc: i32| l.at(rr, cc);
    let v2 = at(img, r, c) * 2.0;
    Derivatives {
        gradient: [
            (at(img, r, c + 1) - at(img, r, c - 1)) * deriv_scale,
            (at(img, r + 1, c) - at(img, r - 1, c)) * deriv_scale,
            (at(next, r, c) - at(prev, r, c)) * deriv_scale,
        ],
        dxx: (at(img, r, c + 1) + at(img, r, c - 1) - v2) * second_deriv_scale,
        dyy: (at(img, r + 1, c) + at(img, r - 1, c) - v2) * second_deriv_scale,
        dss: (at(next, r, c) + at(prev, r, c) - v2) * second_deriv_scale,
        dxy: (at(img, r + 1, c + 1) - at(img, r + 1, c - 1) - at(img, r - 1, c + 1) + at(img, r - 1, c - 1))
            * cross_deriv_scale,
        dxs: (at(next, r, c + 1) - at(next, r, c - 1) - at(prev, r, c + 1) + at(prev, r, c - 1)) * cross_deriv_scale,
        dys: (at(next, r + 1, c) - at(next, r - 1, c) - at(prev, r + 1, c) + at(prev, r - 1, c)) * cross_deriv_scale,
    }
}

/// OpenCV's `adjustLocalExtrema` (float DoG).
fn refine(dog: &[ScaleLevel<'_>], o: usize, layer0: usize, r0: i32, c0: i32, params: &DetectParams) -> Option<Refined> {
    let layers = params.octave_layers;
    let per_dog = layers + 2;
    let img_scale = 1.0f32 / 255.0;
    let (mut layer, mut r, mut c) = (layer0 as i32, r0, c0);
    let (mut xi, mut xr, mut xc) = (0f32, 0f32, 0f32);
    let mut step = 0;
    while step < MAX_STEPS {
        let img = dog[o * per_dog + layer as usize];
        let d = derivatives(dog, o * per_dog + layer as usize, r, c);
        let h = [[d.dxx, d.dxy, d.dxs], [d.dxy, d.dyy, d.dys], [d.dxs, d.dys, d.dss]];
        let x = solve3(&h, &d.gradient);
        xi = -x[2];
        xr = -x[1];
        xc = -x[0];
        if xi.abs() < 0.5 && xr.abs() < 0.5 && xc.abs() < 0.5 {
            break;
        }
        let limit = (i32::MAX / 3) as f32;
        if xi.abs() > limit || xr.abs() > limit || xc.abs() > limit {
            return None;
        }
        c += round_to_i32(xc);
        r += round_to_i32(xr);
        layer += round_to_i32(xi);
        if layer < 1
            || layer > layers as i32
            || c < BORDER
            || c >= img.width as i32 - BORDER
            || r < BORDER
            || r >= img.height as i32 - BORDER
        {
            return None;
        }
        step += 1;
    }
    if step >= MAX_STEPS {
        return None;
    }
    let img = dog[o * per_dog + layer as usize];
    let d = derivatives(dog, o * per_dog + layer as usize, r, c);
    let (d_d, dxx, dyy, dxy) = (d.gradient, d.dxx, d.dyy, d.dxy);
    let t = ((0.0 + d_d[0] * xc) + d_d[1] * xr) + d_d[2] * xi;
    let contr = img.at(r, c) * img_scale + t * 0.5;
    if contr.abs() * (layers as f32) < params.contrast_threshold {
        return None;
    }
    let tr = dxx + dyy;
    let det = dxx * dyy - dxy * dxy;
    let edge = params.edge_threshold;
    if det <= 0.0 || tr * tr * edge >= (edge + 1.0) * (edge + 1.0) * det {
        return None;
    }
    let octave_scale = (1i32 << o) as f32;
    let offset = round_to_i32_f64((f64::from(xi) + 0.5) * 255.0);
    Some(Refined {
        x: (c as f32 + xc) * octave_scale,
        y: (r as f32 + xr) * octave_scale,
        octave: o as i32 + (layer << 8) + (offset << 16),
        size: params.sigma * 2f32.powf((layer as f32 + xi) / layers as f32) * octave_scale * 2.0,
        response: contr.abs(),
        o,
        layer: layer as usize,
        r,
        c,
    })
}

fn round_to_i32_f64(v: f64) -> i32 {
    v.round_ties_even() as i32
}

/// OpenCV's `Matx33f::solve(…, DECOMP_LU)`: Cramer's rule in float (a zero determinant gives 0).
fn solve3(a: &[[f32; 3]; 3], b: &[f32; 3]) -> [f32; 3] {
    let det = a[0][0] * (a[1][1] * a[2][2] - a[2][1] * a[1][2]) - a[0][1] * (a[1][0] * a[2][2] - a[2][0] * a[1][2])
        + a[0][2] * (a[1][0] * a[2][1] - a[2][0] * a[1][1]);
    if det == 0.0 {
        return [0.0; 3];
    }
    let d = 1.0 / det;
    [
        d * (b[0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (b[1] * a[2][2] - a[1][2] * b[2])
            + a[0][2] * (b[1] * a[2][1] - a[1][1] * b[2])),
        d * (a[0][0] * (b[1] * a[2][2] - a[1][2] * b[2]) - b[0] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * b[2] - b[1] * a[2][0])),
        d * (a[0][0] * (a[1][1] * b[2] - b[1] * a[2][1]) - a[0][1] * (a[1][0] * b[2] - b[1] * a[2][0])
            + b[0] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])),
    ]
}

/// OpenCV's orientation assignment: one keypoint per histogram peak within 0.8 of the highest,
/// rescaled from the doubled image to input pixels as `detect` does.
fn orient(gauss: &[ScaleLevel<'_>], kp: &Refined, params: &DetectParams, out: &mut Vec<DetectedKeypoint>) {
    let layers = params.octave_layers;
    let scl_octv = kp.size * 0.5 / (1i32 << kp.o) as f32;
    let level = gauss[kp.o * (layers + 3) + kp.layer];
    let hist = orientation_histogram(
        level,
        kp.c,
        kp.r,
        round_to_i32(ORI_RADIUS * scl_octv),
        ORI_SIGMA_FACTOR * scl_octv,
    );
    let omax = hist.iter().copied().fold(hist[0], f32::max);
    let mag_thr = omax * ORI_PEAK_RATIO;
    let n = ORI_BINS;
    for j in 0..n {
        let l = if j > 0 { j - 1 } else { n - 1 };
        let r2 = if j < n - 1 { j + 1 } else { 0 };
        if hist[j] > hist[l] && hist[j] > hist[r2] && hist[j] >= mag_thr {
            let bin = j as f32 + 0.5 * (hist[l] - hist[r2]) / (hist[l] - 2.0 * hist[j] + hist[r2]);
            let bin = if bin < 0.0 {
                n as f32 + bin
            } else if bin >= n as f32 {
                bin - n as f32
            } else {
                bin
            };
            let angle = opposite_angle_deg((360.0 / n as f32) * bin);
            // detect() with the input doubled: octave −1 and half the coordinates and size.
            out.push(DetectedKeypoint {
                x: kp.x * 0.5,
                y: kp.y * 0.5,
                size: kp.size * 0.5,
                angle,
                response: kp.response,
                octave: (kp.octave & !255) | ((kp.octave - 1) & 255),
            });
        }
    }
}

/// OpenCV's `calcOrientationHist`: gradient directions around (x, y) weighted by magnitude
/// and a Gaussian of σ `sigma`, in 36 bins, smoothed by [1 4 6 4 1]/16. The Gaussian is taken
/// as a row factor times a column factor, and each row's samples are computed in a loop the
/// compiler vectorises (dispatched to AVX2 where the CPU has it).
fn orientation_histogram(img: ScaleLevel<'_>, x0: i32, y0: i32, radius: i32, sigma: f32) -> [f32; ORI_BINS] {
    pulp::Arch::new().dispatch(OrientationKernel {
        img,
        x0,
        y0,
        radius,
        sigma,
    })
}

struct OrientationKernel<'a> {
    img: ScaleLevel<'a>,
    x0: i32,
    y0: i32,
    radius: i32,
    sigma: f32,
}

impl pulp::WithSimd for OrientationKernel<'_> {
    type Output = [f32; ORI_BINS];

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> [f32; ORI_BINS] {
        let Self {
            img,
            x0,
            y0,
            radius,
            sigma,
        } = self;
        let n = ORI_BINS;
        let expf_scale = -1.0 / (2.0 * sigma * sigma);
        let mut temp = [0f32; ORI_BINS + 4];
        let (rows, cols) = (img.height as i32, img.width as i32);
        let (j0, j1) = ((-radius).max(1 - x0), radius.min(cols - 2 - x0));
        if j0 <= j1 {
            let len = (j1 - j0 + 1) as usize;
            // The arithmetic runs over the row rounded up to whole vectors, the extra samples
            // with zero gradient and weight (the loop remainder would cost as much as the rest).
            let padded = len.next_multiple_of(LANES);
            let mut column_weight: Vec<f32> = (j0..=j1).map(|j| exp_neg((j * j) as f32 * expf_scale)).collect();
            column_weight.resize(padded, 0.0);
            // Fresh per keypoint, not reused: in reused vectors the compiler can no longer tell
            // these apart and the loop below loses its vector code (25 % more detection time).
            let (mut value, mut bin) = (vec![0f32; padded], vec![0u32; padded]);
            let (mut dx, mut dy) = (vec![0f32; padded], vec![0f32; padded]);
            let c0 = (x0 + j0) as usize;
            for i in -radius..=radius {
                let y = y0 + i;
                if y <= 0 || y >= rows - 1 {
                    continue;
                }
                let here = &img.row(y)[c0 - 1..c0 + len + 1];
                let (above, below) = (&img.row(y - 1)[c0..c0 + len], &img.row(y + 1)[c0..c0 + len]);
                let row_weight = exp_neg((i * i) as f32 * expf_scale);
                row_gradients(here, above, below, &mut dx[..len], &mut dy[..len]);
                for k in 0..padded {
                    let (dx, dy) = (dx[k], dy[k]);
                    let ori = fast_atan2_deg(dy, dx);
                    let b = ((n as f32 / 360.0) * ori).round_ties_even();
                    let b = if b >= n as f32 { b - n as f32 } else { b };
                    let b = if b < 0.0 { b + n as f32 } else { b };
                    bin[k] = small_whole_to_u32(b);
                    value[k] = (row_weight * column_weight[k]) * (dx * dx + dy * dy).sqrt();
                }
                for (&b, &v) in bin[..len].iter().zip(&value[..len]) {
                    temp[2 + (b as usize).min(n - 1)] += v;
                }
            }
        }
        temp[1] = temp[n + 1];
        temp[0] = temp[n];
        temp[n + 2] = temp[2];
        temp[n + 3] = temp[3];
        let mut hist = [0f32; ORI_BINS];
        for (i, h) in hist.iter_mut().enumerate() {
            let t = |k: usize| temp[i + k];
            // OpenCV's SIMD order: (t−2 + t+2)/16 + ((t−1 + t+1)·4/16 + t0·6/16).
            *h = (t(0) + t(4)) * (1.0 / 16.0) + ((t(1) + t(3)) * (4.0 / 16.0) + t(2) * (6.0 / 16.0));
        }
        hist
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_blob_is_found_at_its_centre_and_scale() {
        // A Gaussian blob of σ 3 px on a flat field (taken as the doubled input): a DoG
        // minimum (bright blob → negative DoG) at its centre, where the scale-normalised
        // Laplacian of a Gaussian blob peaks, at σ = the blob's σ.
        let (w, h) = (96usize, 80usize);
        let (cx, cy, s) = (47.0f32, 39.0f32, 3.0f32);
        let base: Vec<f32> = (0..h * w)
            .map(|k| {
                let (x, y) = ((k % w) as f32, (k / w) as f32);
                40.0 + 150.0 * (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * s * s)).exp()
            })
            .collect();
        // A pyramid by repeated exact Gaussian blurs is out of scope here; blur with the
        // separable kernel of each step's σ.
        let layers = 3;
        let sigma = 1.6f32;
        let k = 2f32.powf(1.0 / layers as f32);
        let mut levels: Vec<Vec<f32>> = vec![blur(&base, w, h, (sigma * sigma - 1.0).sqrt())];
        for i in 1..layers + 3 {
            let prev = k.powi(i as i32 - 1) * sigma;
            let step = ((prev * k).powi(2) - prev * prev).sqrt();
            levels.push(blur(levels.last().expect("a level"), w, h, step));
        }
        let gauss: Vec<ScaleLevel<'_>> = levels
            .iter()
            .map(|p| ScaleLevel {
                pixels: p,
                width: w,
                height: h,
            })
            .collect();
        let params = DetectParams {
            octave_layers: layers,
            contrast_threshold: 0.02,
            edge_threshold: 10.0,
            sigma,
        };
        let kps = detect(&gauss, &params);
        assert!(!kps.is_empty(), "the blob is found");
        let best = kps
            .iter()
            .max_by(|a, b| a.response.total_cmp(&b.response))
            .expect("a keypoint");
        // Doubled-image coordinates are halved in the output.
        assert!(
            (best.x - cx * 0.5).abs() < 0.3 && (best.y - cy * 0.5).abs() < 0.3,
            "at {}, {}",
            best.x,
            best.y
        );
        // size is 2σ in the doubled image, halved in the output: σ itself.
        assert!((best.size - s).abs() < 0.5, "scale {}", best.size);
        // A round blob has no edge response and all the keypoints sit on it.
        assert!(kps
            .iter()
            .all(|k| (k.x - cx * 0.5).abs() < 2.0 && (k.y - cy * 0.5).abs() < 2.0));
    }

    #[test]
    fn a_flat_image_has_no_keypoints() {
        let (w, h) = (64usize, 64usize);
        let flat = vec![100f32; w * h];
        let gauss: Vec<ScaleLevel<'_>> = (0..6)
            .map(|_| ScaleLevel {
                pixels: &flat,
                width: w,
                height: h,
            })
            .collect();
        let params = DetectParams {
            octave_layers: 3,
            contrast_threshold: 0.02,
            edge_threshold: 10.0,
            sigma: 1.6,
        };
        assert!(detect(&gauss, &params).is_empty());
    }

    #[test]
    fn cramer_solves_a_known_system() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.25], [0.5, 0.25, 2.0]];
        let x = [1.0f32, -2.0, 0.5];
        let b = [
            a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2],
            a[1][0] * x[0] + a[1][1] * x[1] + a[1][2] * x[2],
            a[2][0] * x[0] + a[2][1] * x[1] + a[2][2] * x[2],
        ];
        let got = solve3(&a, &b);
        assert!(got.iter().zip(&x).all(|(g, w)| (g - w).abs() < 1e-5), "{got:?}");
        assert_eq!(solve3(&[[0.0; 3]; 3], &b), [0.0; 3]);
    }

    fn blur(src: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
        let radius = (sigma * 4.0).ceil() as i32;
        let kernel: Vec<f32> = (-radius..=radius)
            .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
            .collect();
        let total: f32 = kernel.iter().sum();
        let kernel: Vec<f32> = kernel.iter().map(|v| v / total).collect();
        let clamp = |v: i32, n: usize| v.clamp(0, n as i32 - 1) as usize;
        let mut tmp = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                tmp[y * w + x] = (-radius..=radius)
                    .map(|i| kernel[(i + radius) as usize] * src[y * w + clamp(x as i32 + i, w)])
                    .sum();
            }
        }
        let mut out = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                out[y * w + x] = (-radius..=radius)
                    .map(|i| kernel[(i + radius) as usize] * tmp[clamp(y as i32 + i, h) * w + x])
                    .sum();
            }
        }
        out
    }
}
