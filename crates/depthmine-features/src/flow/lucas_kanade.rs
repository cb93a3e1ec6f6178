//! Pyramidal Lucas–Kanade (Bouguet's formulation) for one corner: bilinear windows, the
//! Gauss–Newton update per level, the round trip.

use super::pyramid::Level;
use super::{FlowFrame, FlowOptions};

/// Smallest mean squared gradient along a window's weaker direction, (grey levels / px)².
const MIN_EIGENVALUE: f32 = 0.05;

/// Where a window centred at `p` samples a level: its top-left pixel and the bilinear weights,
/// the same for every pixel of the window. `None` when `p` itself is outside the level.
#[derive(Clone, Copy)]
struct Window {
    x: isize,
    y: isize,
    weights: [f32; 4],
    /// Whether every sample lies inside the level (else coordinates are clamped: borders
    /// replicated, as OpenCV's tracker does).
    inside: bool,
}

fn window_at(level: &Level, p: [f32; 2], radius: usize) -> Option<Window> {
    let (w, h) = (level.width as f32, level.height as f32);
    if !(p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= w - 1.0 && p[1] <= h - 1.0) {
        return None;
    }
    let (x0, y0) = (p[0] - radius as f32, p[1] - radius as f32);
    let (ix, iy) = (x0.floor(), y0.floor());
    let (fx, fy) = (x0 - ix, y0 - iy);
    let side = (2 * radius + 1) as f32;
    Some(Window {
        x: ix as isize,
        y: iy as isize,
        weights: [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy],
        inside: ix >= 0.0 && iy >= 0.0 && ix + side + 1.0 <= w && iy + side + 1.0 <= h,
    })
}

/// Samples `image` (a level's `width × height` plane) over a window, row-major into `out`.
fn sample(image: &[f32], width: usize, height: usize, at: Window, side: usize, out: &mut Vec<f32>) {
    out.clear();
    let wt = at.weights;
    if at.inside {
        let start = at.y as usize * width + at.x as usize;
        for r in 0..side {
            let top = &image[start + r * width..][..side + 1];
            let bottom = &image[start + (r + 1) * width..][..side + 1];
            out.extend(
                top.windows(2)
                    .zip(bottom.windows(2))
                    .map(|(t, b)| wt[0] * t[0] + wt[1] * t[1] + wt[2] * b[0] + wt[3] * b[1]),
            );
        }
        return;
    }
    let col = |x: isize| x.clamp(0, width as isize - 1) as usize;
    let row = |y: isize| y.clamp(0, height as isize - 1) as usize * width;
    for r in 0..side as isize {
        let (top, bottom) = (row(at.y + r), row(at.y + r + 1));
        for c in 0..side as isize {
            let (left, right) = (col(at.x + c), col(at.x + c + 1));
            out.push(
                wt[0] * image[top + left]
                    + wt[1] * image[top + right]
                    + wt[2] * image[bottom + left]
                    + wt[3] * image[bottom + right],
            );
        }
    }
}

/// Scratch buffers of one tracking.
#[derive(Default)]
pub(super) struct Scratch {
    template: Vec<f32>,
    dx: Vec<f32>,
    dy: Vec<f32>,
    target: Vec<f32>,
}

/// Σ (template − target)·∇ over a window, in lanes of 8 (so the loop vectorises and its
/// order, hence its rounding, is fixed).
fn mismatch(template: &[f32], target: &[f32], dx: &[f32], dy: &[f32]) -> [f32; 2] {
    const LANES: usize = 8;
    let (mut ax, mut ay) = ([0f32; LANES], [0f32; LANES]);
    let n = template.len() / LANES * LANES;
    for (((t, j), gx), gy) in template[..n]
        .chunks_exact(LANES)
        .zip(target[..n].chunks_exact(LANES))
        .zip(dx[..n].chunks_exact(LANES))
        .zip(dy[..n].chunks_exact(LANES))
    {
        for k in 0..LANES {
            let e = t[k] - j[k];
            ax[k] += e * gx[k];
            ay[k] += e * gy[k];
        }
    }
    let (mut bx, mut by) = (ax.iter().sum::<f32>(), ay.iter().sum::<f32>());
    for i in n..template.len() {
        let e = template[i] - target[i];
        bx += e * dx[i];
        by += e * dy[i];
    }
    [bx, by]
}

/// Tracks `p` (thumbnail pixels of `from`) into `to`; `None` when it is lost (its window leaves
/// the image or has no texture).
pub(super) fn track(
    from: &FlowFrame,
    to: &FlowFrame,
    p: [f32; 2],
    options: &FlowOptions,
    s: &mut Scratch,
) -> Option<[f32; 2]> {
    let levels = from.levels.len().min(to.levels.len());
    let (radius, side) = (options.window_radius_px, 2 * options.window_radius_px + 1);
    let n = (side * side) as f32;
    let mut guess = [0f32; 2];
    for l in (0..levels).rev() {
        let scale = 1.0 / (1u32 << l) as f32;
        let (a, b) = (&from.levels[l], &to.levels[l]);
        let pl = [p[0] * scale, p[1] * scale];
        let at = window_at(a, pl, radius)?;
        sample(&a.pixels, a.width, a.height, at, side, &mut s.template);
        sample(&a.dx, a.width, a.height, at, side, &mut s.dx);
        sample(&a.dy, a.width, a.height, at, side, &mut s.dy);
        let (mut gxx, mut gxy, mut gyy) = (0f32, 0f32, 0f32);
        for (gx, gy) in s.dx.iter().zip(&s.dy) {
            gxx += gx * gx;
            gxy += gx * gy;
            gyy += gy * gy;
        }
        let det = gxx * gyy - gxy * gxy;
        let min_eig = 0.5 * ((gxx + gyy) - ((gxx - gyy).powi(2) + 4.0 * gxy * gxy).sqrt()) / n;
        // A window whose weaker gradient direction averages below ~0.2 grey levels per pixel
        // has no texture to track (its update would be noise).
        if min_eig.is_nan() || min_eig <= MIN_EIGENVALUE || det <= 0.0 {
            return None;
        }
        let mut v = [0f32; 2];
        for _ in 0..options.max_iterations {
            let q = [pl[0] + guess[0] + v[0], pl[1] + guess[1] + v[1]];
            let at = window_at(b, q, radius)?;
            sample(&b.pixels, b.width, b.height, at, side, &mut s.target);
            let [bx, by] = mismatch(&s.template, &s.target, &s.dx, &s.dy);
            let step = [(gyy * bx - gxy * by) / det, (gxx * by - gxy * bx) / det];
            v[0] += step[0];
            v[1] += step[1];
            if step[0] * step[0] + step[1] * step[1] < options.epsilon_px * options.epsilon_px {
                break;
            }
        }
        guess = if l > 0 {
            [2.0 * (guess[0] + v[0]), 2.0 * (guess[1] + v[1])]
        } else {
            [guess[0] + v[0], guess[1] + v[1]]
        };
    }
    let q = [p[0] + guess[0], p[1] + guess[1]];
    let (w, h) = to.size();
    (q[0] >= 0.0 && q[1] >= 0.0 && q[0] <= w as f32 - 1.0 && q[1] <= h as f32 - 1.0).then_some(q)
}

/// Whether `q` (in `b`), tracked back into `a`, lands within the tolerance of `p`.
pub(super) fn round_trip_holds(
    a: &FlowFrame,
    b: &FlowFrame,
    p: [f32; 2],
    q: [f32; 2],
    options: &FlowOptions,
    s: &mut Scratch,
) -> bool {
    track(b, a, q, options, s).is_some_and(|back| (back[0] - p[0]).hypot(back[1] - p[1]) <= options.max_round_trip_px)
}
