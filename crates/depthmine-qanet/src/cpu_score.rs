//! Scoring without burn: the trained QANet as plain f32 matrices, a batch of records stacked
//! into one point matrix so each layer is one GEMM (nalgebra → matrixmultiply, SIMD), then a
//! per-record max-pool. Same function as [`crate::QaNet::forward`] (tested to 1e-4); faster for
//! inference because nothing is taped, padded or dispatched per op. Training stays in burn.

use nalgebra::DMatrix;

use crate::cues::{Ablation, RecordCues, Standardization, POINT_DIM, RECON_DIM};

/// One fully connected layer: `y = x·W + b`, `W` is d_in × d_out.
#[derive(Debug, Clone)]
pub struct DenseLayer {
    pub weight: DMatrix<f32>,
    pub bias: Vec<f32>,
}

impl DenseLayer {
    /// From row-major d_in × d_out weights (the model file's layout).
    pub fn from_row_major(d_in: usize, d_out: usize, weight: &[f32], bias: &[f32]) -> Self {
        Self {
            weight: DMatrix::from_row_slice(d_in, d_out, weight),
            bias: bias.to_vec(),
        }
    }

    fn apply(&self, x: &DMatrix<f32>, relu: bool) -> DMatrix<f32> {
        let mut y = x * &self.weight;
        for (mut col, &b) in y.column_iter_mut().zip(&self.bias) {
            for v in col.iter_mut() {
                *v += b;
                if relu && *v < 0.0 {
                    *v = 0.0;
                }
            }
        }
        y
    }
}

/// QANet for inference on the CPU.
#[derive(Debug, Clone)]
pub struct CpuQaNet {
    pub point: Vec<DenseLayer>,
    pub recon: Vec<DenseLayer>,
    pub head: Vec<DenseLayer>,
}

fn mlp(layers: &[DenseLayer], mut x: DMatrix<f32>, relu_last: bool) -> DMatrix<f32> {
    for (k, l) in layers.iter().enumerate() {
        x = l.apply(&x, relu_last || k + 1 < layers.len());
    }
    x
}

/// Records per stacked GEMM: large enough for efficient GEMMs, small enough for the cache.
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
            let mut x = DMatrix::<f32>::zeros(total, POINT_DIM);
            let mut row = 0;
            for c in chunk {
                for p in &c.points {
                    for d in 0..POINT_DIM {
                        x[(row, d)] = (p[d] - s.point_mean[d]) / s.point_std[d] * pmask[d];
                    }
                    row += 1;
                }
                row += usize::from(c.points.is_empty());
            }
            let features = mlp(&self.point, x, true);
            let width = features.ncols();
            let recon_width = self.recon.last().map_or(0, |l| l.weight.ncols());
            let mut joined = DMatrix::<f32>::zeros(chunk.len(), width + recon_width);
            let mut start = 0;
            for (i, c) in chunk.iter().enumerate() {
                let n = c.points.len().max(1);
                for col in 0..width {
                    let v = if c.points.is_empty() {
                        -1.0
                    } else {
                        features.column(col).rows(start, n).max()
                    };
                    joined[(i, col)] = v;
                }
                start += n;
            }
            let mut r = DMatrix::<f32>::zeros(chunk.len(), RECON_DIM);
            for (i, c) in chunk.iter().enumerate() {
                for d in 0..RECON_DIM {
                    r[(i, d)] = (c.recon[d] - s.recon_mean[d]) / s.recon_std[d] * rmask[d];
                }
            }
            let recon = mlp(&self.recon, r, true);
            for i in 0..chunk.len() {
                for k in 0..recon_width {
                    joined[(i, width + k)] = recon[(i, k)];
                }
            }
            let scores = mlp(&self.head, joined, false);
            out.extend(scores.column(0).iter().map(|&v| f64::from(v)));
        }
        out
    }
}
