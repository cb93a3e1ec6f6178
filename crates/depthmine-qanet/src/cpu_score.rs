//! Scoring without burn: the trained QANet as plain f32 matrices, a batch of records stacked
//! into one point matrix, then a per-record max-pool. Same function as [`crate::QaNet::forward`]
//! (tested to 1e-4); faster for inference because nothing is taped, padded or dispatched per op.
//! Training stays in burn.
//!
//! The layer kernel is our own, not a BLAS: every output is `bias + Σ_k x_k·w_k` summed in the
//! same order, with no fused multiply-add, so a score is bit-identical on every x86-64 CPU
//! (a GEMM library picks FMA or plain kernels at run time and blocks differently by size) and
//! does not depend on which other records share its batch. It is tiled in registers and
//! dispatched at run time to AVX2 (same operations, wider vectors).

use crate::cues::{Ablation, RecordCues, Standardization, PAPER_POINT_DIM, POINT_DIM, RECON_DIM};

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
        let mut y = Rows::zeros(0, self.d_out);
        self.apply_to(x, &mut y, relu);
        y
    }

    /// [`Self::apply`] into `y`, reusing its memory (every output is overwritten).
    fn apply_to(&self, x: &Rows, y: &mut Rows, relu: bool) {
        y.cols = self.d_out;
        y.data.resize(x.len() * self.d_out, 0.0);
        pulp::Arch::new().dispatch(LayerKernel {
            layer: self,
            x,
            y,
            relu,
        });
    }

    /// `y = x·W + b` (then ReLU): tiles of [`TILE_ROWS`] rows × [`TILE_COLS`] outputs are
    /// summed in registers over k, each weight row loaded once per tile instead of once per
    /// row; every output is still `bias + x_0·w_0 + x_1·w_1 + …` in that order.
    #[inline(always)]
    fn apply_into(&self, x: &Rows, y: &mut Rows, relu: bool) {
        let (d_in, d_out) = (self.d_in, self.d_out);
        let rows = x.len();
        let full_cols = d_out - d_out % TILE_COLS;
        let mut r0 = 0;
        while r0 + TILE_ROWS <= rows {
            let xt = &x.data[r0 * d_in..(r0 + TILE_ROWS) * d_in];
            for j0 in (0..full_cols).step_by(TILE_COLS) {
                let mut acc = [[0f32; TILE_COLS]; TILE_ROWS];
                for row in acc.iter_mut() {
                    row.copy_from_slice(&self.bias[j0..j0 + TILE_COLS]);
                }
                for k in 0..d_in {
                    let w = &self.weight[k * d_out + j0..k * d_out + j0 + TILE_COLS];
                    let w: [f32; TILE_COLS] = std::array::from_fn(|c| w[c]);
                    for (i, row) in acc.iter_mut().enumerate() {
                        let a = xt[i * d_in + k];
                        for (o, &wc) in row.iter_mut().zip(&w) {
                            *o += a * wc;
                        }
                    }
                }
                for (i, row) in acc.iter().enumerate() {
                    let out = &mut y.row_mut(r0 + i)[j0..j0 + TILE_COLS];
                    for (o, &v) in out.iter_mut().zip(row) {
                        *o = if relu { v.max(0.0) } else { v };
                    }
                }
            }
            for r in r0..r0 + TILE_ROWS {
                self.apply_row(x.row(r), &mut y.row_mut(r)[full_cols..], full_cols, relu);
            }
            r0 += TILE_ROWS;
        }
        for r in r0..rows {
            self.apply_row(x.row(r), y.row_mut(r), 0, relu);
        }
    }

    /// Outputs `first..d_out` of one row (the tails the tiles leave), in the same order.
    #[inline(always)]
    fn apply_row(&self, x: &[f32], out: &mut [f32], first: usize, relu: bool) {
        out.copy_from_slice(&self.bias[first..]);
        for (k, &a) in x.iter().enumerate() {
            let w = &self.weight[k * self.d_out + first..(k + 1) * self.d_out];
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
}

/// One layer applied under [`pulp`]'s run-time dispatch: the kernel is compiled once per
/// instruction set (AVX2 where the CPU has it, ~2× the baseline SSE2 build) and does the same
/// operations in the same order in each, so the bits do not depend on the CPU. A `WithSimd`
/// type rather than a closure: a closure is not reliably inlined into the dispatched body.
struct LayerKernel<'a> {
    layer: &'a DenseLayer,
    x: &'a Rows,
    y: &'a mut Rows,
    relu: bool,
}

impl pulp::WithSimd for LayerKernel<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.layer.apply_into(self.x, self.y, self.relu);
    }
}

/// Rows per register tile of [`DenseLayer::apply_into`].
const TILE_ROWS: usize = 4;
/// Outputs per register tile (two AVX vectors).
const TILE_COLS: usize = 16;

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

/// Point rows taken through every layer of the point MLP at a time: a block's activations
/// stay in cache, and scoring a chunk holds [`POINT_BLOCK`] rows per layer instead of all of
/// its points (~25 MiB at a thousand points per record). Each row's outputs are the same
/// bits either way: a row is computed on its own.
const POINT_BLOCK: usize = 256;

/// Reusable buffers of the blocked point MLP.
struct PointScratch {
    x: Rows,
    a: Rows,
    b: Rows,
}

impl PointScratch {
    /// Scratch for a point MLP taking `dim` cues (the first `dim` of each row).
    fn new(dim: usize) -> Self {
        Self {
            x: Rows::zeros(0, dim),
            a: Rows::zeros(0, 0),
            b: Rows::zeros(0, 0),
        }
    }
}

/// Max-pools the point MLP's output over `rows` (standardised point cues, of which the first
/// `scratch`'s width are the network's input) into `pooled`, which the caller set to −∞.
fn pool_points(
    layers: &[DenseLayer],
    mut rows: impl Iterator<Item = [f32; POINT_DIM]>,
    scratch: &mut PointScratch,
    pooled: &mut [f32],
) {
    loop {
        let x = &mut scratch.x;
        x.data.clear();
        for p in rows.by_ref().take(POINT_BLOCK) {
            x.data.extend_from_slice(&p[..x.cols]);
        }
        if x.data.is_empty() {
            return;
        }
        let (mut from, mut to) = (&mut scratch.a, &mut scratch.b);
        for (k, l) in layers.iter().enumerate() {
            l.apply_to(if k == 0 { &scratch.x } else { from }, to, true);
            std::mem::swap(&mut from, &mut to);
        }
        let features: &Rows = if layers.is_empty() { &scratch.x } else { from };
        for r in 0..features.len() {
            for (m, &v) in pooled.iter_mut().zip(features.row(r)) {
                *m = m.max(v);
            }
        }
    }
}

/// Records per stacked batch (bounds memory; the result does not depend on it).
const CHUNK: usize = 64;

impl CpuQaNet {
    /// Scores of `cues` (standardised and ablated as in training).
    pub fn score(&self, cues: &[RecordCues], standardization: &Standardization, ablation: &Ablation) -> Vec<f64> {
        let (pmask, rmask) = ablation.masks();
        let s = standardization;
        let mut out = Vec::with_capacity(cues.len());
        let width = self.point.last().map_or(POINT_DIM, |l| l.d_out);
        let recon_width = self.recon.last().map_or(0, |l| l.d_out);
        let mut scratch = PointScratch::new(self.point.first().map_or(PAPER_POINT_DIM, |l| l.d_in));
        for chunk in cues.chunks(CHUNK) {
            let mut joined = Rows::zeros(chunk.len(), width + recon_width);
            for (i, c) in chunk.iter().enumerate() {
                let pooled = &mut joined.row_mut(i)[..width];
                if c.points.is_empty() {
                    // A record without points pools to −1, as burn's masked padding does.
                    pooled.fill(-1.0);
                } else {
                    pooled.fill(f32::NEG_INFINITY);
                    let rows = c.points.iter().map(|p| s.point(p, &pmask));
                    pool_points(&self.point, rows, &mut scratch, pooled);
                }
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

    /// A small deterministic generator (xorshift32): no dependency on rand's algorithms.
    fn xorshift(mut state: u32) -> impl FnMut() -> u32 {
        move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state
        }
    }

    fn cues(seed: u32, n: usize) -> RecordCues {
        let mut bits = xorshift(seed.wrapping_mul(2_654_435_761).wrapping_add(1));
        let mut next = move || (bits() % 20_000) as f32 / 10_000.0 - 1.0;
        RecordCues {
            points: (0..n).map(|_| std::array::from_fn(|_| next())).collect(),
            recon: std::array::from_fn(|_| next()),
        }
    }

    /// The tiled, dispatched kernel gives the bits of the plain loop `bias + Σ_k x_k·w_k`
    /// (in k order, no FMA) for every shape: full tiles, column tails and row tails.
    #[test]
    fn tiled_layer_matches_the_plain_sum_bit_for_bit() {
        let mut bits = xorshift(0x9E37_79B9);
        let mut next = move || (bits() % 20_000) as f32 / 7_000.0 - 1.4;
        for (rows, d_in, d_out) in [
            (9, 6, 64),
            (4, 64, 128),
            (7, 128, 256),
            (5, 288, 64),
            (3, 64, 1),
            (11, 2, 37),
        ] {
            let weight: Vec<f32> = (0..d_in * d_out).map(|_| next()).collect();
            let bias: Vec<f32> = (0..d_out).map(|_| next()).collect();
            let layer = DenseLayer::from_row_major(d_in, d_out, &weight, &bias);
            let x = Rows {
                cols: d_in,
                data: (0..rows * d_in).map(|_| next()).collect(),
            };
            for relu in [false, true] {
                let y = layer.apply(&x, relu);
                for r in 0..rows {
                    for j in 0..d_out {
                        let mut v = bias[j];
                        for k in 0..d_in {
                            v += x.data[r * d_in + k] * weight[k * d_out + j];
                        }
                        let v = if relu { v.max(0.0) } else { v };
                        assert_eq!(
                            y.data[r * d_out + j].to_bits(),
                            v.to_bits(),
                            "{rows}×{d_in}→{d_out} ({r}, {j})"
                        );
                    }
                }
            }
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

    /// The point MLP taken a block of rows at a time pools to the bits of the whole point
    /// matrix through each layer in turn, for records shorter than, as long as and longer than
    /// a block.
    #[test]
    fn blocked_point_pooling_is_the_whole_matrix_pooled() {
        let model = crate::model_file::from_json(SHIPPED_MODEL_JSON, "shipped", &crate::default_device(false))
            .expect("shipped model");
        let (pmask, _) = model.ablation.masks();
        let mut scratch = PointScratch::new(PAPER_POINT_DIM);
        for (k, n) in [1, POINT_BLOCK - 1, POINT_BLOCK, POINT_BLOCK + 1, 3 * POINT_BLOCK + 17]
            .into_iter()
            .enumerate()
        {
            let c = cues(100 + k as u32, n);
            let rows: Vec<[f32; POINT_DIM]> = c
                .points
                .iter()
                .map(|p| model.standardization.point(p, &pmask))
                .collect();
            let whole = Rows {
                cols: PAPER_POINT_DIM,
                data: rows.iter().flat_map(|r| r[..PAPER_POINT_DIM].iter().copied()).collect(),
            };
            let features = mlp(&model.cpu.point, whole, true);
            let mut want = vec![f32::NEG_INFINITY; features.cols];
            for r in 0..features.len() {
                for (m, &v) in want.iter_mut().zip(features.row(r)) {
                    *m = m.max(v);
                }
            }
            let mut got = vec![f32::NEG_INFINITY; features.cols];
            pool_points(&model.cpu.point, rows.into_iter(), &mut scratch, &mut got);
            assert!(
                got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()),
                "{n} points"
            );
            assert!(got.iter().all(|v| v.is_finite()), "every output pooled ({n} points)");
        }
    }
}
