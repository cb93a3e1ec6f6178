//! Keypoints and descriptors of one image: computed once per frame, reused by
//! every pair the frame is in.

use crate::options::CapOrder;

/// Descriptor length.
pub const DESCRIPTOR_LEN: usize = 128;

/// A keypoint in pixels (docs/architecture.md §3: (0, 0) is the centre of the top-left pixel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoint {
    /// x, pixels ((0, 0) is the centre of the top-left pixel).
    pub x: f32,
    /// y, pixels.
    pub y: f32,
    /// Diameter of the described neighbourhood, px.
    pub size: f32,
    /// Orientation, radians, clockwise from +x (image y points down).
    pub angle_rad: f32,
    /// Detector response (contrast of the extremum).
    pub response: f32,
}

/// The features of one image.
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Keypoints in canonical order.
    pub keypoints: Vec<Keypoint>,
    /// `keypoints.len() × 128`, row-major, each row of unit L2 norm.
    pub descriptors: Vec<f32>,
}

impl Features {
    /// Number of keypoints.
    pub fn len(&self) -> usize {
        self.keypoints.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.keypoints.is_empty()
    }

    /// Descriptor of keypoint `i` (128 values, unit norm).
    pub fn descriptor(&self, i: usize) -> &[f32] {
        &self.descriptors[i * DESCRIPTOR_LEN..(i + 1) * DESCRIPTOR_LEN]
    }

    /// Builds features from raw SIFT output: normalises descriptors (RootSIFT or L2), drops
    /// duplicates and non-finite rows, keeps at most `cap` keypoints in `order`, and sorts
    /// keypoints into a canonical order (row, column, size, angle) so the result never depends
    /// on how a backend's threads interleaved.
    pub fn from_raw(
        width: u32,
        height: u32,
        keypoints: Vec<Keypoint>,
        raw: &[f32],
        root_sift: bool,
        cap: usize,
        order: CapOrder,
    ) -> Self {
        // Sized up front, as are the two vectors built from it below: a frame's features are
        // held while its pairs need them, and a vector grown by doubling holds up to twice its
        // contents.
        let mut rows: Vec<(Keypoint, [f32; DESCRIPTOR_LEN])> = Vec::with_capacity(keypoints.len());
        rows.extend(
            keypoints
                .into_iter()
                .zip(raw.chunks_exact(DESCRIPTOR_LEN))
                .filter_map(|(kp, d)| {
                    let mut desc = [0f32; DESCRIPTOR_LEN];
                    desc.copy_from_slice(d);
                    normalize_descriptor(&mut desc, root_sift).then_some((kp, desc))
                })
                .filter(|(kp, _)| kp.x.is_finite() && kp.y.is_finite()),
        );
        if rows.len() > cap {
            // Ties fall back to the position, so the kept set does not depend on the order the
            // backend listed keypoints in.
            let by_position = |a: &Keypoint, b: &Keypoint| a.y.total_cmp(&b.y).then(a.x.total_cmp(&b.x));
            match order {
                CapOrder::Strongest => {
                    rows.sort_by(|(a, _), (b, _)| b.response.total_cmp(&a.response).then(by_position(a, b)))
                }
                CapOrder::LargestScales => rows.sort_by(|(a, _), (b, _)| {
                    b.size
                        .total_cmp(&a.size)
                        .then(b.response.total_cmp(&a.response))
                        .then(by_position(a, b))
                }),
            }
            rows.truncate(cap);
        }
        rows.sort_by(|a, b| {
            a.0.y
                .total_cmp(&b.0.y)
                .then(a.0.x.total_cmp(&b.0.x))
                .then(a.0.size.total_cmp(&b.0.size))
                .then(a.0.angle_rad.total_cmp(&b.0.angle_rad))
        });
        rows.dedup_by(|a, b| a.0 == b.0 && a.1 == b.1);
        let mut descriptors = Vec::with_capacity(rows.len() * DESCRIPTOR_LEN);
        for (_, d) in &rows {
            descriptors.extend_from_slice(d);
        }
        Self {
            width,
            height,
            keypoints: rows.iter().map(|(k, _)| *k).collect(),
            descriptors,
        }
    }
}

/// Descriptor values are rounded to multiples of 1/`DESCRIPTOR_STEPS` (0.05 % of the unit norm).
///
/// Why: with every value k/2048 (k ≤ 2048, all ≥ 0), each product is a multiple of 2⁻²² and
/// each partial sum of a dot product lies below 4, so every step of the matcher's GEMM is
/// exact in f32. The distances are then the same bits whatever kernel the GEMM library picks
/// at run time (FMA or not, AVX or SSE) and in whatever order it sums: matching does not
/// depend on the CPU.
pub const DESCRIPTOR_STEPS: f32 = 2048.0;

/// RootSIFT (L1-normalise, square root) or L2 normalisation in place, then rounding to
/// multiples of 1/[`DESCRIPTOR_STEPS`]; false for a zero or non-finite descriptor.
pub fn normalize_descriptor(d: &mut [f32], root_sift: bool) -> bool {
    if !d.iter().all(|v| v.is_finite()) {
        return false;
    }
    if root_sift {
        let l1: f32 = d.iter().map(|v| v.abs()).sum();
        if l1 <= 0.0 {
            return false;
        }
        for v in d.iter_mut() {
            *v = (v.abs() / l1).sqrt();
        }
    } else {
        let l2: f32 = d.iter().map(|v| v * v).sum::<f32>().sqrt();
        if l2 <= 0.0 {
            return false;
        }
        for v in d.iter_mut() {
            *v /= l2;
        }
    }
    for v in d.iter_mut() {
        *v = crate::round::round_half_away(*v * DESCRIPTOR_STEPS) / DESCRIPTOR_STEPS;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn root_sift_rows_have_unit_l2_norm() {
        let mut d: Vec<f32> = (0..128).map(|i| (i % 7) as f32).collect();
        assert!(normalize_descriptor(&mut d, true));
        let n: f32 = d.iter().map(|v| v * v).sum();
        // Rounding to 1/2048 moves the norm by at most 128 · 2 · 2⁻¹² ≈ 0.06 in theory, far
        // less in practice.
        assert!((n - 1.0).abs() < 2e-3, "{n}");
        assert!(d.iter().all(|v| (v * DESCRIPTOR_STEPS).fract() == 0.0), "quantised");
        let mut z = vec![0f32; 128];
        assert!(!normalize_descriptor(&mut z, true));
    }

    /// Issue #12, finding 11: the matcher's GEMM picks FMA or plain kernels at run time. With
    /// quantised descriptors every dot product is exact, so any summation order, fused or not,
    /// gives the same bits.
    #[test]
    fn quantised_dot_products_are_exact_in_any_order() {
        let mut state = 0x9e37_79b9u32;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            (state % 1000) as f32
        };
        for _ in 0..200 {
            let mut a: Vec<f32> = (0..128).map(|_| next()).collect();
            let mut b: Vec<f32> = (0..128).map(|_| next() * next()).collect();
            assert!(normalize_descriptor(&mut a, true) && normalize_descriptor(&mut b, true));
            let forward = a.iter().zip(&b).fold(0f32, |s, (x, y)| s + x * y);
            let backward = a.iter().zip(&b).rev().fold(0f32, |s, (x, y)| s + x * y);
            let fused = a.iter().zip(&b).fold(0f32, |s, (x, y)| x.mul_add(*y, s));
            let pairs: f32 = a
                .chunks(8)
                .zip(b.chunks(8))
                .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f32>())
                .sum();
            let exact: f64 = a.iter().zip(&b).map(|(x, y)| f64::from(*x) * f64::from(*y)).sum();
            assert_eq!(f64::from(forward), exact);
            for other in [backward, fused, pairs] {
                assert_eq!(forward.to_bits(), other.to_bits());
            }
        }
    }

    #[test]
    fn from_raw_is_canonical_and_capped() {
        let kp = |x: f32, y: f32, size: f32, r: f32| Keypoint {
            x,
            y,
            size,
            angle_rad: 0.0,
            response: r,
        };
        let raw: Vec<f32> = (0..4 * 128).map(|i| 1.0 + (i % 5) as f32).collect();
        // Strong small keypoints and weak large ones.
        let keypoints = vec![
            kp(5.0, 9.0, 2.0, 1.0),
            kp(1.0, 2.0, 2.0, 3.0),
            kp(7.0, 2.0, 8.0, 0.5),
            kp(3.0, 4.0, 16.0, 0.2),
        ];
        let strongest = Features::from_raw(100, 100, keypoints.clone(), &raw, true, 2, CapOrder::Strongest);
        assert_eq!(strongest.len(), 2);
        let xy = |f: &Features| f.keypoints.iter().map(|k| (k.x, k.y)).collect::<Vec<_>>();
        assert_eq!(
            xy(&strongest),
            vec![(1.0, 2.0), (5.0, 9.0)],
            "the two strongest, in canonical order"
        );
        assert_eq!(strongest.descriptors.len(), 2 * 128);
        let largest = Features::from_raw(100, 100, keypoints.clone(), &raw, true, 2, CapOrder::LargestScales);
        assert_eq!(
            xy(&largest),
            vec![(7.0, 2.0), (3.0, 4.0)],
            "the two largest: the smallest scales go first"
        );
        // The order the backend listed them in does not matter.
        let mut reversed = keypoints.clone();
        reversed.reverse();
        let raw_reversed: Vec<f32> = raw.chunks(128).rev().flatten().copied().collect();
        let again = Features::from_raw(100, 100, reversed, &raw_reversed, true, 2, CapOrder::LargestScales);
        assert_eq!(again, largest);
        let all = Features::from_raw(100, 100, keypoints, &raw, true, 10, CapOrder::LargestScales);
        assert_eq!(all.len(), 4, "a cap above the count keeps every keypoint");
    }

    #[test]
    fn the_cap_grows_with_the_image_area() {
        let o = crate::SiftOptions::default();
        assert_eq!(o.cap_for(640, 480), 4096);
        assert_eq!(o.cap_for(320, 240), 4096, "never below max_features");
        assert_eq!(o.cap_for(1280, 960), 4 * 4096);
        let fixed = crate::SiftOptions {
            cap_scales_with_area: false,
            ..o
        };
        assert_eq!(fixed.cap_for(1280, 960), 4096);
    }
}
