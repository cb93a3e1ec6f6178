//! The thumbnail pyramid of a frame and its Shi–Tomasi corners.

use super::FlowOptions;

/// One pyramid level: intensities (0–255) and their Scharr derivatives.
pub(super) struct Level {
    pub(super) width: usize,
    pub(super) height: usize,
    pub(super) pixels: Vec<f32>,
    pub(super) dx: Vec<f32>,
    pub(super) dy: Vec<f32>,
}

impl Level {
    pub(super) fn new(width: usize, height: usize, pixels: Vec<f32>) -> Self {
        let (mut dx, mut dy) = (vec![0f32; width * height], vec![0f32; width * height]);
        // Scharr derivatives (OpenCV's for Lucas–Kanade), normalised to intensity per pixel;
        // the 1-pixel border stays 0 (no window reaches it).
        for y in 1..height - 1 {
            let (up, mid, down) = (
                &pixels[(y - 1) * width..],
                &pixels[y * width..],
                &pixels[(y + 1) * width..],
            );
            for x in 1..width - 1 {
                let i = y * width + x;
                dx[i] = (3.0 * (up[x + 1] - up[x - 1] + down[x + 1] - down[x - 1]) + 10.0 * (mid[x + 1] - mid[x - 1]))
                    / 32.0;
                dy[i] = (3.0 * (down[x - 1] - up[x - 1] + down[x + 1] - up[x + 1]) + 10.0 * (down[x] - up[x])) / 32.0;
            }
        }
        Self {
            width,
            height,
            pixels,
            dx,
            dy,
        }
    }

    /// The next level: a 5-tap binomial blur ([1 4 6 4 1] / 16, borders replicated), every
    /// other pixel.
    pub(super) fn down(&self) -> Self {
        let (w, h) = (self.width, self.height);
        let (nw, nh) = (w / 2, h / 2);
        let tap = [1.0f32, 4.0, 6.0, 4.0, 1.0];
        let clamp = |v: isize, n: usize| v.clamp(0, n as isize - 1) as usize;
        // Horizontal pass at the kept columns, then vertical at the kept rows.
        let mut rows = vec![0f32; nw * h];
        for y in 0..h {
            let src = &self.pixels[y * w..(y + 1) * w];
            let out = &mut rows[y * nw..(y + 1) * nw];
            let at = |c: isize| (0..5).map(|k| tap[k] * src[clamp(c + k as isize - 2, w)]).sum::<f32>() / 16.0;
            // Columns whose taps all lie inside need no clamping.
            let interior = 1..nw.saturating_sub(1).max(1);
            for x in 0..nw {
                out[x] = if interior.contains(&x) && 2 * x + 2 < w {
                    let s = &src[2 * x - 2..2 * x + 3];
                    (s[0] + 4.0 * s[1] + 6.0 * s[2] + 4.0 * s[3] + s[4]) / 16.0
                } else {
                    at(2 * x as isize)
                };
            }
        }
        let mut out = vec![0f32; nw * nh];
        for y in 0..nh {
            let c = 2 * y as isize;
            for (k, t) in tap.iter().enumerate() {
                let src = &rows[clamp(c + k as isize - 2, h) * nw..][..nw];
                for (o, s) in out[y * nw..(y + 1) * nw].iter_mut().zip(src) {
                    *o += t * s / 16.0;
                }
            }
        }
        Self::new(nw, nh, out)
    }

    /// Shi–Tomasi corners: local maxima (among the 8 neighbours on a grid of every second
    /// pixel) of the minimum eigenvalue of the 3 × 3 gradient covariance, at least `quality_level` of the largest, strongest first, `min_distance_px`
    /// apart, away from the border by a window.
    pub(super) fn corners(&self, options: &FlowOptions) -> Vec<[f32; 2]> {
        let (w, h) = (self.width, self.height);
        // The gradient covariance summed over 3 × 3 around every second pixel each way (a
        // quarter of the work: the tracker needs textured points, not exact corner positions),
        // then its smaller eigenvalue.
        let (gw, gh) = (w.saturating_sub(1) / 2, h.saturating_sub(1) / 2);
        let mut eig = vec![0f32; gw * gh];
        for j in 1..gh {
            let y = 2 * j;
            for i in 1..gw {
                let x = 2 * i;
                let (mut a, mut b, mut c) = (0f32, 0f32, 0f32);
                for row in y - 1..=y + 1 {
                    let (gx, gy) = (&self.dx[row * w + x - 1..][..3], &self.dy[row * w + x - 1..][..3]);
                    for k in 0..3 {
                        a += gx[k] * gx[k];
                        b += gx[k] * gy[k];
                        c += gy[k] * gy[k];
                    }
                }
                eig[j * gw + i] = 0.5 * ((a + c) - ((a - c) * (a - c) + 4.0 * b * b).sqrt());
            }
        }
        let best = eig.iter().copied().fold(0f32, f32::max);
        if best <= 0.0 {
            return Vec::new();
        }
        let floor = best * options.quality_level;
        // Grid cells whose pixel keeps a window's margin from the border.
        let margin = (options.window_radius_px + 2).div_ceil(2);
        let mut candidates: Vec<(f32, usize, usize)> = Vec::new();
        for j in margin.max(1)..gh.saturating_sub(margin).max(1) {
            let (up, mid, down) = (
                &eig[(j - 1) * gw..j * gw],
                &eig[j * gw..(j + 1) * gw],
                &eig[(j + 1) * gw..(j + 2) * gw],
            );
            for i in margin.max(1)..gw.saturating_sub(margin).max(1) {
                let v = mid[i];
                // Without short-circuits: on texture the tests are coin flips, and one rarely
                // taken branch beats nine mispredicted ones.
                let is_max = (v >= floor)
                    & (v >= mid[i - 1])
                    & (v >= mid[i + 1])
                    & (v >= up[i - 1])
                    & (v >= up[i])
                    & (v >= up[i + 1])
                    & (v >= down[i - 1])
                    & (v >= down[i])
                    & (v >= down[i + 1]);
                if is_max {
                    candidates.push((v, 2 * i, 2 * j));
                }
            }
        }
        // Strongest first, ties by position so the order is the same everywhere. Only the
        // strongest few hundred are usually needed: sort those, the rest only if they run out.
        let order =
            |p: &(f32, usize, usize), q: &(f32, usize, usize)| q.0.total_cmp(&p.0).then((p.2, p.1).cmp(&(q.2, q.1)));
        let head = (8 * options.max_corners).max(400).min(candidates.len());
        if head < candidates.len() {
            candidates.select_nth_unstable_by(head, order);
        }
        candidates[..head].sort_unstable_by(order);
        let cell = options.min_distance_px.max(1.0);
        let (gw, gh) = (
            (w as f32 / cell).ceil() as usize + 1,
            (h as f32 / cell).ceil() as usize + 1,
        );
        let mut grid: Vec<Vec<[f32; 2]>> = vec![Vec::new(); gw * gh];
        let mut kept = Vec::new();
        let min_d2 = options.min_distance_px * options.min_distance_px;
        let mut take = |chosen: &[(f32, usize, usize)], kept: &mut Vec<[f32; 2]>| {
            for &(_, x, y) in chosen {
                if kept.len() == options.max_corners {
                    return;
                }
                let p = [x as f32, y as f32];
                let (cx, cy) = ((p[0] / cell) as usize, (p[1] / cell) as usize);
                let near = (cy.saturating_sub(1)..=(cy + 1).min(gh - 1)).any(|gy| {
                    (cx.saturating_sub(1)..=(cx + 1).min(gw - 1)).any(|gx| {
                        grid[gy * gw + gx]
                            .iter()
                            .any(|q| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) < min_d2)
                    })
                });
                if !near {
                    grid[cy * gw + cx].push(p);
                    kept.push(p);
                }
            }
        };
        take(&candidates[..head], &mut kept);
        if kept.len() < options.max_corners && head < candidates.len() {
            let rest = &mut candidates[head..];
            rest.sort_unstable_by(order);
            take(rest, &mut kept);
        }
        kept
    }
}
