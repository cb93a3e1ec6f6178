//! The relative-depth ranking loss (Chen et al. 2016; paper §4.2): per pair
//! ln(1 + exp(−r (z_A − z_B))) for r = ±1 and (z_A − z_B)² for r = 0, averaged over pairs.

use burn::tensor::activation::softplus;
use burn::tensor::{Int, Tensor, TensorData};

/// Pairs of a batch as flat pixel indices into `[B·H·W]` and relations.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PairIndices {
    /// Flat pixel index of point A of each pair in the batch's output.
    pub a: Vec<i64>,
    /// Flat pixel index of point B.
    pub b: Vec<i64>,
    /// The relation r of each pair.
    pub relation: Vec<f32>,
}

impl PairIndices {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// Whether there is no pair.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }
}

/// The pixel of a normalised coordinate ((pixel + 0.5) / size), clamped into the image.
pub fn pixel(v: f32, size: usize) -> usize {
    ((v * size as f32).floor().max(0.0) as usize).min(size - 1)
}

/// Mean ranking loss of `depth` (`[B, 1, H, W]`) on `pairs`.
pub fn ranking_loss(depth: Tensor<4>, pairs: &PairIndices) -> Tensor<1> {
    let device = depth.device();
    let n: usize = depth.dims().iter().product();
    let flat: Tensor<1> = depth.reshape([n]);
    let p = pairs.len();
    let idx = |v: &[i64]| Tensor::<1, Int>::from_data(TensorData::new(v.to_vec(), [p]), &device);
    let diff = flat.clone().select(0, idx(&pairs.a)) - flat.select(0, idx(&pairs.b));
    let r = Tensor::<1>::from_data(TensorData::new(pairs.relation.clone(), [p]), &device);
    let ordinal: Vec<f32> = pairs.relation.iter().map(|r| f32::from(u8::from(*r != 0.0))).collect();
    let ordinal = Tensor::<1>::from_data(TensorData::new(ordinal, [p]), &device);
    let equal = ordinal.clone().neg() + 1.0;
    let ranking = softplus(-(r * diff.clone()), 1.0) * ordinal;
    let squared = diff.clone() * diff * equal;
    (ranking + squared).mean()
}

/// The same loss on plain numbers: `(z_A, z_B, r)` per pair (the reference the tensor version is
/// tested against).
pub fn ranking_loss_reference(pairs: &[(f64, f64, i8)]) -> f64 {
    if pairs.is_empty() {
        return 0.0;
    }
    pairs
        .iter()
        .map(|&(za, zb, r)| {
            let d = za - zb;
            if r == 0 {
                d * d
            } else {
                (-f64::from(r) * d).exp().ln_1p()
            }
        })
        .sum::<f64>()
        / pairs.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu_device;

    #[test]
    fn reference_matches_hand_computed_values() {
        // r = +1, z_A − z_B = 0: ln 2; r = −1, d = 1: ln(1 + e); r = 0, d = 0.5: 0.25.
        let l = ranking_loss_reference(&[(1.0, 1.0, 1), (2.0, 1.0, -1), (0.5, 0.0, 0)]);
        let expected = (2f64.ln() + (1.0 + 1f64.exp()).ln() + 0.25) / 3.0;
        assert!((l - expected).abs() < 1e-12, "{l} vs {expected}");
        // A correct ordering with a large margin costs almost nothing.
        assert!(ranking_loss_reference(&[(10.0, 0.0, 1)]) < 1e-4);
        assert_eq!(ranking_loss_reference(&[]), 0.0);
    }

    #[test]
    fn tensor_loss_equals_the_reference_including_r_zero() {
        let device = cpu_device(false);
        // B = 1, 2×3 image: z = 0, 1, 2 / 3, 4, 5 (row-major).
        let z: Vec<f32> = (0..6).map(|v| v as f32 * 0.5).collect();
        let depth = Tensor::<4>::from_data(TensorData::new(z.clone(), [1, 1, 2, 3]), &device);
        let pairs = PairIndices {
            a: vec![0, 5, 2, 4],
            b: vec![1, 3, 2, 1],
            relation: vec![1.0, -1.0, 0.0, 0.0],
        };
        let got = f64::from(ranking_loss(depth, &pairs).into_scalar::<f32>());
        let reference = ranking_loss_reference(&[
            (f64::from(z[0]), f64::from(z[1]), 1),
            (f64::from(z[5]), f64::from(z[3]), -1),
            (f64::from(z[2]), f64::from(z[2]), 0),
            (f64::from(z[4]), f64::from(z[1]), 0),
        ]);
        assert!((got - reference).abs() < 1e-6, "{got} vs {reference}");
    }
}
