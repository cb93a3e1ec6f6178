//! A separable Gaussian blur of float images that gives `cv::GaussianBlur`'s bits (OpenCV
//! 4.6, `CV_32F`, `BORDER_REFLECT_101`, its portable build), for the SIFT scale space.
//!
//! OpenCV's portable path is what SIFT here runs on (the same bits on every CPU), and it was
//! the largest piece of a frame's pyramid (~4.6 ms a 640×360 frame). This one does the same
//! IEEE operations in the same order — a row pass Σₖ kₖ·xₖ from the left end of the kernel,
//! then a column pass k₀·x₀ + Σₖ kₖ·(x₊ₖ + x₋ₖ) outwards from the centre, products and sums
//! rounded one at a time (no FMA) — over whole rows the compiler vectorises, compiled for
//! AVX2 as well as SSE2 and picked at run time. The kernel itself comes from OpenCV's
//! `getGaussianKernel` (the caller passes it), whose bit-exact soft-float exponential is not
//! worth writing again.

/// `index` reflected into `0..len` without repeating the edge (`gfedcb|abcdefgh|gfedcba`), as
/// OpenCV's `borderInterpolate` for `BORDER_REFLECT_101`.
fn reflect_101(mut index: i64, len: usize) -> usize {
    let len = len as i64;
    if len == 1 {
        return 0;
    }
    while index < 0 || index >= len {
        index = if index < 0 { -index } else { 2 * len - 2 - index };
    }
    index as usize
}

/// Blurs the row-major `width × height` image `src` into `out` by the separable symmetric
/// `kernel` (odd length, centre in the middle) along rows, then columns; `scratch` holds the
/// row pass (kept by the caller, so that a pyramid allocates it once).
///
/// # Panics
/// If `kernel` has even length, or `src` or `out` is not `width × height` long.
pub(crate) fn gaussian_blur(
    src: &[f32],
    width: usize,
    height: usize,
    kernel: &[f32],
    out: &mut [f32],
    scratch: &mut Vec<f32>,
) {
    assert!(kernel.len() % 2 == 1, "odd kernel");
    assert!(src.len() == width * height && out.len() == width * height, "image size");
    if width == 0 || height == 0 {
        return;
    }
    if scratch.len() < width * height {
        scratch.resize(width * height, 0.0);
    }
    pulp::Arch::new().dispatch(Blur {
        src,
        width,
        height,
        kernel,
        rows: &mut scratch[..width * height],
        out,
    });
}

struct Blur<'a> {
    src: &'a [f32],
    width: usize,
    height: usize,
    kernel: &'a [f32],
    rows: &'a mut [f32],
    out: &'a mut [f32],
}

impl pulp::WithSimd for Blur<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self {
            src,
            width,
            height,
            kernel,
            rows,
            out,
        } = self;
        // OpenCV blurs a one-pixel-wide (or -high) image only along its length.
        let (row_kernel, column_kernel) = match (width, height) {
            (1, _) => (&[1.0f32][..], kernel),
            (_, 1) => (kernel, &[1.0f32][..]),
            _ => (kernel, kernel),
        };
        let radius = row_kernel.len() / 2;
        // Rows first, every source row once (OpenCV filters each source row into a ring of
        // rows and reads the column borders from it: the same values).
        let mut padded = vec![0f32; width + 2 * radius];
        for (y, dst) in rows.chunks_exact_mut(width).enumerate() {
            let row = &src[y * width..][..width];
            padded[radius..radius + width].copy_from_slice(row);
            for x in (0..radius).chain(radius + width..width + 2 * radius) {
                padded[x] = row[reflect_101(x as i64 - radius as i64, width)];
            }
            row_pass(&padded, row_kernel, dst);
        }
        let centre = &column_kernel[column_kernel.len() / 2..];
        let rows = &*rows;
        let mut taps: Vec<(&[f32], &[f32])> = Vec::with_capacity(centre.len());
        for (y, dst) in out.chunks_exact_mut(width).enumerate() {
            let row = |offset: i64| &rows[reflect_101(y as i64 + offset, height) * width..][..width];
            taps.clear();
            taps.extend((1..centre.len() as i64).map(|k| (row(k), row(-k))));
            column_pass(row(0), &taps, centre, dst);
        }
    }
}

/// Outputs per block: the block's sums stay in registers over all taps.
const BLOCK: usize = 32;

/// `dst[x] = Σₖ kernel[k]·padded[x + k]`, k from 0 up.
#[inline(always)]
fn row_pass(padded: &[f32], kernel: &[f32], dst: &mut [f32]) {
    let (first, rest) = (kernel[0], &kernel[1..]);
    let mut blocks = dst.chunks_exact_mut(BLOCK);
    let mut x = 0;
    for block in &mut blocks {
        let mut acc = [0f32; BLOCK];
        for (a, &p) in acc.iter_mut().zip(&padded[x..x + BLOCK]) {
            *a = first * p;
        }
        for (k, &c) in rest.iter().enumerate() {
            for (a, &p) in acc.iter_mut().zip(&padded[x + k + 1..x + k + 1 + BLOCK]) {
                *a += c * p;
            }
        }
        block.copy_from_slice(&acc);
        x += BLOCK;
    }
    for (i, d) in blocks.into_remainder().iter_mut().enumerate() {
        let x = x + i;
        *d = first * padded[x];
        for (k, &c) in rest.iter().enumerate() {
            *d += c * padded[x + k + 1];
        }
    }
}

/// `dst[x] = centre[0]·middle[x] + Σₖ centre[k]·(below_k[x] + above_k[x])`, k from 1 out.
#[inline(always)]
fn column_pass(middle: &[f32], taps: &[(&[f32], &[f32])], centre: &[f32], dst: &mut [f32]) {
    let (c0, rest) = (centre[0], &centre[1..]);
    let mut blocks = dst.chunks_exact_mut(BLOCK);
    let mut x = 0;
    for block in &mut blocks {
        let mut acc = [0f32; BLOCK];
        for (a, &m) in acc.iter_mut().zip(&middle[x..x + BLOCK]) {
            *a = c0 * m;
        }
        for (&c, &(below, above)) in rest.iter().zip(taps) {
            for ((a, &b), &u) in acc.iter_mut().zip(&below[x..x + BLOCK]).zip(&above[x..x + BLOCK]) {
                *a += c * (b + u);
            }
        }
        block.copy_from_slice(&acc);
        x += BLOCK;
    }
    for (i, d) in blocks.into_remainder().iter_mut().enumerate() {
        let x = x + i;
        *d = c0 * middle[x];
        for (&c, &(below, above)) in rest.iter().zip(taps) {
            *d += c * (below[x] + above[x]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflection_skips_the_edge_pixel() {
        let got: Vec<usize> = (-3..8).map(|i| reflect_101(i, 5)).collect();
        assert_eq!(got, vec![3, 2, 1, 0, 1, 2, 3, 4, 3, 2, 1]);
        assert_eq!(reflect_101(-7, 3), 1);
        assert_eq!(reflect_101(4, 1), 0);
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        use pulp::WithSimd;
        let (w, h) = (77, 41);
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let src: Vec<f32> = (0..w * h)
            .map(|_| crate::sift_descriptor::tests::xorshift(&mut state) * 255.0)
            .collect();
        let kernel: Vec<f32> = (0..17).map(|i| 1.0 / (1.0 + (i as f32 - 8.0).powi(2))).collect();
        let mut dispatched = vec![0f32; w * h];
        gaussian_blur(&src, w, h, &kernel, &mut dispatched, &mut Vec::new());
        let mut scalar = vec![1f32; w * h];
        Blur {
            src: &src,
            width: w,
            height: h,
            kernel: &kernel,
            rows: &mut vec![0f32; w * h],
            out: &mut scalar,
        }
        .with_simd(pulp::Scalar::new());
        assert!(dispatched.iter().zip(&scalar).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn a_normalised_kernel_keeps_a_flat_image_and_its_mass() {
        let kernel = [0.0625f32, 0.25, 0.375, 0.25, 0.0625];
        let (w, h) = (9, 7);
        let flat = vec![10.0f32; w * h];
        let mut out = vec![0f32; w * h];
        let mut scratch = Vec::new();
        gaussian_blur(&flat, w, h, &kernel, &mut out, &mut scratch);
        assert!(out.iter().all(|&v| (v - 10.0).abs() < 1e-5));
        // An impulse away from the borders spreads into the kernel's outer product.
        let mut impulse = vec![0f32; w * h];
        impulse[3 * w + 4] = 1.0;
        gaussian_blur(&impulse, w, h, &kernel, &mut out, &mut scratch);
        for (i, &ky) in kernel.iter().enumerate() {
            for (j, &kx) in kernel.iter().enumerate() {
                let v = out[(1 + i) * w + 2 + j];
                assert!((v - kx * ky).abs() < 1e-7, "({i}, {j}): {v}");
            }
        }
        let total: f32 = out.iter().sum();
        assert!((total - 1.0).abs() < 1e-6);
    }
}
