//! Half-size RGB previews straight from 4:2:0 planes: each preview pixel is the mean of a 2×2
//! block of luma with the block's own chroma sample, turned into RGB by the BT.601 matrix
//! (swscale's default for unflagged YUV), in integer arithmetic.
//!
//! Every frame of a video is previewed (for shot detection and the pre-screen), so the preview
//! is most of the colour conversion: swscale's exact (`BITEXACT | ACCURATE_RND`) area scaler
//! took ~1 ms per 640×360 frame, about as long as decoding it. Integers make the result the
//! same on every CPU, and the kernel is compiled for AVX2 as well as SSE2 and picked at run
//! time. Against swscale's area-scaled preview it is 1–2 levels brighter on average (swscale's
//! exact path sits that far below the BT.601 matrix) and differs more at sharp chroma edges,
//! where swscale interpolates chroma sited half a pixel away: see the tests in `video_file`.

/// The planes of a decoded 4:2:0 frame (luma full size, chroma half size each way).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Yuv420<'a> {
    /// Luma rows, `y_stride` bytes apart.
    pub y: &'a [u8],
    pub y_stride: usize,
    /// Blue-difference chroma rows.
    pub u: &'a [u8],
    pub u_stride: usize,
    /// Red-difference chroma rows.
    pub v: &'a [u8],
    pub v_stride: usize,
    /// Luma size, pixels (both even).
    pub width: usize,
    pub height: usize,
    /// Full-range ("JPEG") levels instead of studio range (16–235 luma, 16–240 chroma).
    pub full_range: bool,
}

impl Yuv420<'_> {
    /// Whether the planes hold what the size and strides promise.
    pub(crate) fn is_consistent(&self) -> bool {
        let (w, h) = (self.width, self.height);
        let fits = |plane: &[u8], stride: usize, cols: usize, rows: usize| {
            rows == 0 || (stride >= cols && plane.len() >= stride * (rows - 1) + cols)
        };
        w % 2 == 0
            && h % 2 == 0
            && w > 0
            && h > 0
            && fits(self.y, self.y_stride, w, h)
            && fits(self.u, self.u_stride, w / 2, h / 2)
            && fits(self.v, self.v_stride, w / 2, h / 2)
    }
}

/// Fixed-point scale of the matrix coefficients.
const SHIFT: u32 = 16;

/// BT.601 YUV → RGB coefficients in units of 2^-SHIFT, for a luma value given as the sum
/// of four samples.
#[derive(Debug, Clone, Copy)]
struct Matrix {
    /// Luma gain (per summed sample: a quarter of the per-value gain).
    y_gain: i32,
    /// Luma offset of the four-sample sum.
    y_offset: i32,
    r_from_v: i32,
    g_from_u: i32,
    g_from_v: i32,
    b_from_u: i32,
}

impl Matrix {
    fn bt601(full_range: bool) -> Self {
        // Studio range stretches 219 luma and 224 chroma levels to 255.
        let (y_scale, c_scale, y_black) = if full_range {
            (1.0, 1.0, 0)
        } else {
            (255.0 / 219.0, 255.0 / 224.0, 16)
        };
        let fixed = |c: f64| (c * f64::from(1u32 << SHIFT)).round() as i32;
        Self {
            y_gain: fixed(y_scale / 4.0),
            y_offset: 4 * y_black,
            r_from_v: fixed(1.402 * c_scale),
            g_from_u: fixed(0.344_136 * c_scale),
            g_from_v: fixed(0.714_136 * c_scale),
            b_from_u: fixed(1.772 * c_scale),
        }
    }
}

/// The half-size preview of `planes`, tightly packed RGB8 rows of `width / 2` pixels.
///
/// # Panics
/// If the planes are not consistent with the size ([`Yuv420::is_consistent`]).
pub(crate) fn half_size_rgb(planes: &Yuv420<'_>) -> Vec<u8> {
    assert!(planes.is_consistent(), "4:2:0 planes do not match their size");
    let (pw, ph) = (planes.width / 2, planes.height / 2);
    let mut out = vec![0u8; pw * ph * 3];
    pulp::Arch::new().dispatch(Kernel {
        planes,
        matrix: Matrix::bt601(planes.full_range),
        out: &mut out,
    });
    out
}

struct Kernel<'a, 'b> {
    planes: &'b Yuv420<'a>,
    matrix: Matrix,
    out: &'b mut [u8],
}

impl pulp::WithSimd for Kernel<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self { planes, matrix: m, out } = self;
        let pw = planes.width / 2;
        let mut sums = vec![0i32; pw];
        let round = 1i32 << (SHIFT - 1);
        for (py, out_row) in out.chunks_exact_mut(pw * 3).enumerate() {
            let top = &planes.y[2 * py * planes.y_stride..][..2 * pw];
            let bottom = &planes.y[(2 * py + 1) * planes.y_stride..][..2 * pw];
            let u = &planes.u[py * planes.u_stride..][..pw];
            let v = &planes.v[py * planes.v_stride..][..pw];
            for ((s, t), b) in sums.iter_mut().zip(top.chunks_exact(2)).zip(bottom.chunks_exact(2)) {
                *s = i32::from(t[0]) + i32::from(t[1]) + i32::from(b[0]) + i32::from(b[1]);
            }
            for (((rgb, &s), &u), &v) in out_row.chunks_exact_mut(3).zip(&sums).zip(u).zip(v) {
                let luma = (s - m.y_offset) * m.y_gain + round;
                let (du, dv) = (i32::from(u) - 128, i32::from(v) - 128);
                let channel = |x: i32| (x >> SHIFT).clamp(0, 255) as u8;
                rgb[0] = channel(luma + m.r_from_v * dv);
                rgb[1] = channel(luma - m.g_from_u * du - m.g_from_v * dv);
                rgb[2] = channel(luma + m.b_from_u * du);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planes<'a>(y: &'a [u8], u: &'a [u8], v: &'a [u8], w: usize, h: usize, full_range: bool) -> Yuv420<'a> {
        Yuv420 {
            y,
            y_stride: w,
            u,
            u_stride: w / 2,
            v,
            v_stride: w / 2,
            width: w,
            height: h,
            full_range,
        }
    }

    #[test]
    fn grey_levels_map_to_grey_and_the_studio_range_is_stretched() {
        let (w, h) = (4, 2);
        for (level, full, want) in [(16u8, false, 0u8), (235, false, 255), (126, false, 128), (77, true, 77)] {
            let y = vec![level; w * h];
            let c = vec![128u8; w * h / 4];
            let rgb = half_size_rgb(&planes(&y, &c, &c, w, h, full));
            assert_eq!(rgb.len(), 2 * 3);
            assert!(rgb.iter().all(|&x| x == want), "level {level}: {rgb:?}");
        }
    }

    #[test]
    fn luma_is_the_mean_of_its_block_and_chroma_gives_the_bt601_colours() {
        // One 2×2 block of luma 100, 102, 104, 106 (mean 103), full range, with pure chroma.
        let y = [100u8, 102, 104, 106];
        let rgb = half_size_rgb(&planes(&y, &[128], &[228], 2, 2, true));
        // R = 103 + 1.402·100, G = 103 − 0.714136·100, B = 103.
        assert_eq!(rgb, vec![243, 32, 103]);
        let rgb = half_size_rgb(&planes(&y, &[28], &[128], 2, 2, true));
        // B = 103 − 1.772·100 clips to 0, G = 103 + 0.344136·100.
        assert_eq!(rgb, vec![103, 137, 0]);
    }

    #[test]
    fn every_instruction_set_gives_the_same_bytes() {
        use pulp::WithSimd;
        let (w, h) = (38, 22);
        let mut s = 0x9E37_79B9u32;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s >> 24) as u8
        };
        let y: Vec<u8> = (0..w * h).map(|_| next()).collect();
        let u: Vec<u8> = (0..w * h / 4).map(|_| next()).collect();
        let v: Vec<u8> = (0..w * h / 4).map(|_| next()).collect();
        let p = planes(&y, &u, &v, w, h, false);
        let dispatched = half_size_rgb(&p);
        let mut scalar = vec![0u8; dispatched.len()];
        Kernel {
            planes: &p,
            matrix: Matrix::bt601(false),
            out: &mut scalar,
        }
        .with_simd(pulp::Scalar::new());
        assert_eq!(dispatched, scalar);
    }

    #[test]
    fn inconsistent_planes_are_refused() {
        let y = vec![0u8; 12];
        let c = vec![0u8; 2];
        assert!(!planes(&y, &c, &c, 3, 4, false).is_consistent(), "odd width");
        assert!(!planes(&y, &c, &c, 4, 4, false).is_consistent(), "short luma");
        assert!(planes(&y, &c, &c, 4, 2, false).is_consistent());
    }
}
