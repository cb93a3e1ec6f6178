//! Scoring without burn: the trained QANet as plain f32 matrices, a batch of records stacked
//! into one point matrix, then a per-record max-pool. Same function as [`crate::QaNet::forward`]
//! (tested to 1e-4); faster for inference because nothing is taped, padded or dispatched per op.
//! Training stays in burn.
//!
//! The layer kernel is our own, not a BLAS: every output is `bias + Σ_k x_k·w_k` summed in the
//! same order, with no fused multiply-add, so a score is bit-identical on every x86-64 CPU
//! (a GEMM library picks FMA or plain kernels at run time and blocks differently by size) and
//! does not depend on which other records share its batch.

use crate::cues::{Ablation, RecordCues, Standardization, POINT_DIM, RECON_DIM};

/// One fully connected layer: `y = x·W + b`, `W` is d_in × d_out, row-major.
#[derive(Debug, Clone)]
pub struct DenseLayer {
    /// Inputs.
    pub d_in: usize,
    /// Outputs.
    pub d_out: usize,
    /// `d_in × d_out` weights, row-major.
    pub weight: Vec<f32>,
    /// `d_out` biases.
    pub bias: Vec<f32>,
}

/// A row-major matrix: `rows` × `cols`.
#[derive(Debug, Clone, PartialEq)]
struct Rows {
    cols: usize,
    data: Vec<f32>,
}

impl Rows {
    fn zeros(rows: usize, cols: usize) -> Self {
        Self {
            cols,
            data: vec![0.0; rows * cols],
        }
    }

    fn row(&self, r: usize) -> &[f32] {
        &self.data[r * self.cols..(r + 1) * self.cols]
    }

    fn row_mut(&mut self, r: usize) -> &mut [f32] {
        &mut self.data[r * self.cols..(r + 1) * self.cols]
    }

    fn len(&self) -> usize {
        self.data.len() / self.cols.max(1)
    }
}

impl DenseLayer {
    /// From row-major d_in × d_out weights (the model file's layout).
    pub fn from_row_major(d_in: usize, d_out: usize, weight: &[f32], bias: &[f32]) -> Self {
        Self {
            d_in,
            d_out,
            weight: weight.to_vec(),
            bias: bias.to_vec(),
        }
    }

    fn apply(&self, x: &Rows, relu: bool) -> Rows {
        let mut y = Rows::zeros(x.len(), self.d_out);
        for r in 0..x.len() {
            let out = y.row_mut(r);
            out.copy_from_slice(&self.bias);
            for (k, &a) in x.row(r).iter().enumerate() {
                let w = &self.weight[k * self.d_out..(k + 1) * self.d_out];
                // Independent outputs: vectorised across j, one fixed order over k.
                for (o, &wj) in out.iter_mut().zip(w) {
                    *o += a * wj;
                }
            }
            if relu {
                for o in out.iter_mut() {
                    *o = o.max(0.0);
                }
            }
        }
        y
    }
}

/// QANet for inference on the CPU.
#[derive(Debug, Clone)]
pub struct CpuQaNet {
    /// The point MLP.
    pub point: Vec<DenseLayer>,
    /// The reconstruction MLP.
    pub recon: Vec<DenseLayer>,
    /// The head.
    pub head: Vec<DenseLayer>,
}

fn mlp(layers: &[DenseLayer], mut x: Rows, relu_last: bool) -> Rows {
    for (k, l) in layers.iter().enumerate() {
        x = l.apply(&x, relu_last || k + 1 < layers.len());
    }
    x
}

/// Records per stacked batch (bounds memory; the result does not depend on it).
const CHUNK: usize = 64;

impl CpuQaNet {
    /// Scores of `cues` (standardised and ablated as in training).
    pub fn score(&self, cues: &[RecordCues], standardization: &Standardization, ablation: &Ablation) -> Vec<f64> {
        let (pmask, rmask) = ablation.masks();
        let s = standardization;
        let mut out = Vec::with_capacity(cues.len());
        for chunk in cues.chunks(CHUNK) {
            let total: usize = chunk.iter().map(|c| c.points.len().max(1)).sum();
            // A record without points takes one (unused) row; it pools to −1, as burn's masked
            // padding does.
            let mut x = Rows::zeros(total, POINT_DIM);
            let mut row = 0;
            for c in chunk {
                for p in &c.points {
                    x.row_mut(row).copy_from_slice(&s.point(p, &pmask));
                    row += 1;
                }
                row += usize::from(c.points.is_empty());
            }
            let features = mlp(&self.point, x, true);
            let width = features.cols;
            let recon_width = self.recon.last().map_or(0, |l| l.d_out);
            let mut joined = Rows::zeros(chunk.len(), width + recon_width);
            let mut start = 0;
            for (i, c) in chunk.iter().enumerate() {
                let n = c.points.len().max(1);
                let pooled = &mut joined.row_mut(i)[..width];
                if c.points.is_empty() {
                    pooled.fill(-1.0);
                } else {
                    pooled.fill(f32::NEG_INFINITY);
                    for r in start..start + n {
                        for (m, &v) in pooled.iter_mut().zip(features.row(r)) {
                            *m = m.max(v);
                        }
                    }
                }
                start += n;
            }
            let mut r = Rows::zeros(chunk.len(), RECON_DIM);
            for (i, c) in chunk.iter().enumerate() {
                r.row_mut(i).copy_from_slice(&s.recon(&c.recon, &rmask));
            }
            let recon = mlp(&self.recon, r, true);
            for i in 0..chunk.len() {
                joined.row_mut(i)[width..].copy_from_slice(recon.row(i));
            }
            let scores = mlp(&self.head, joined, false);
            out.extend((0..scores.len()).map(|i| f64::from(scores.row(i)[0])));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shipped::SHIPPED_MODEL_JSON;

    fn cues(seed: u32, n: usize) -> RecordCues {
        // A small deterministic generator: no dependency on rand's algorithms.
        let mut state = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            (state % 20_000) as f32 / 10_000.0 - 1.0
        };
        RecordCues {
            points: (0..n).map(|_| std::array::from_fn(|_| next())).collect(),
            recon: std::array::from_fn(|_| next()),
        }
    }

    /// Issue #12, finding 11: with a BLAS the score of a record depended on its batch (other
    /// kernels for other sizes). Scored alone or among others, the bits must be equal.
    #[test]
    fn a_score_does_not_depend_on_its_batch() {
        let model = crate::model_file::from_json(SHIPPED_MODEL_JSON, "shipped", &crate::default_device(false))
            .expect("shipped model");
        let all: Vec<RecordCues> = (0..70).map(|k| cues(k, 1 + (k as usize * 37) % 300)).collect();
        let (st, ab) = (&model.standardization, &model.ablation);
        let batch = model.cpu.score(&all, st, ab);
        for (k, c) in all.iter().enumerate() {
            let alone = model.cpu.score(std::slice::from_ref(c), st, ab);
            assert_eq!(alone[0].to_bits(), batch[k].to_bits(), "record {k}");
        }
        let reversed: Vec<RecordCues> = all.iter().rev().cloned().collect();
        let back = model.cpu.score(&reversed, st, ab);
        assert!(back.iter().rev().zip(&batch).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
