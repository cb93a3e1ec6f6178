//! The QANet network (paper §3.2, docs/architecture.md §5): a shared MLP over each point's cues,
//! max-pooled over the points (padding masked so it never wins), an MLP over the two
//! reconstruction cues, both concatenated into fully connected layers giving one score.
//!
//! Sizes: points 6→64→128→256 (8→… with the opt-in depth cue), reconstruction 2→32, head
//! 288→64→1. The widths follow PointNet's classification branch scaled down: the inputs are
//! six numbers, and the pooled code only has to separate reconstructions by quality.

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::relu;
use burn::tensor::{Bool, Device, Tensor, TensorData};

use crate::cues::{Ablation, RecordCues, Standardization, PAPER_POINT_DIM, RECON_DIM};

/// Widths of the point MLP with the paper's cues; with the depth cue the first is
/// [`POINT_DIM`](crate::POINT_DIM) ([`point_widths`]).
pub const POINT_WIDTHS: [usize; 4] = [PAPER_POINT_DIM, 64, 128, 256];

/// Widths of the point MLP of a network trained with `ablation` (its input width is
/// [`Ablation::point_dim`]).
pub fn point_widths(ablation: &Ablation) -> [usize; 4] {
    let mut w = POINT_WIDTHS;
    w[0] = ablation.point_dim();
    w
}
/// Widths of the reconstruction MLP.
pub const RECON_WIDTHS: [usize; 2] = [RECON_DIM, 32];
/// Widths of the head.
pub const HEAD_WIDTHS: [usize; 3] = [256 + 32, 64, 1];

/// QANet (paper §3.2): a point MLP max-pooled, a reconstruction MLP, a head to one score.
#[derive(Module, Debug)]
pub struct QaNet {
    /// The point MLP's layers.
    pub point: Vec<Linear>,
    /// The reconstruction MLP's layers.
    pub recon: Vec<Linear>,
    /// The head's layers.
    pub head: Vec<Linear>,
}

fn layers(widths: &[usize], device: &Device) -> Vec<Linear> {
    widths
        .windows(2)
        .map(|w| LinearConfig::new(w[0], w[1]).init(device))
        .collect()
}

/// Applies `layers` with ReLU between them (and after the last when `relu_last`).
fn mlp<const D: usize>(layers: &[Linear], mut x: Tensor<D>, relu_last: bool) -> Tensor<D> {
    for (k, layer) in layers.iter().enumerate() {
        x = layer.forward(x);
        if relu_last || k + 1 < layers.len() {
            x = relu(x);
        }
    }
    x
}

/// A batch of records as tensors: points `[B, N, D]` (D = [`Ablation::point_dim`], zero-padded),
/// padding mask `[B, N]`, recon `[B, 2]`.
pub struct Batch {
    /// Standardised point cues, zero-padded.
    pub points: Tensor<3>,
    /// `true` where a point is padding.
    pub padding: Tensor<2, Bool>,
    /// Standardised reconstruction cues.
    pub recon: Tensor<2>,
}

impl Batch {
    /// Standardises, ablates and pads `cues` into tensors on `device`.
    pub fn new(cues: &[&RecordCues], standardization: &Standardization, ablation: &Ablation, device: &Device) -> Self {
        let b = cues.len();
        let n = cues.iter().map(|c| c.points.len()).max().unwrap_or(1).max(1);
        let (pmask, rmask) = ablation.masks();
        let s = standardization;
        let dim = ablation.point_dim();
        let mut points = vec![0f32; b * n * dim];
        let mut padding = vec![true; b * n];
        let mut recon = vec![0f32; b * RECON_DIM];
        for (i, c) in cues.iter().enumerate() {
            for (k, p) in c.points.iter().enumerate() {
                padding[i * n + k] = false;
                let at = (i * n + k) * dim;
                points[at..at + dim].copy_from_slice(&s.point(p, &pmask)[..dim]);
            }
            recon[i * RECON_DIM..(i + 1) * RECON_DIM].copy_from_slice(&s.recon(&c.recon, &rmask));
        }
        Self {
            points: Tensor::from_data(TensorData::new(points, [b, n, dim]), device),
            padding: Tensor::from_data(TensorData::new(padding, [b, n]), device),
            recon: Tensor::from_data(TensorData::new(recon, [b, RECON_DIM]), device),
        }
    }
}

impl QaNet {
    /// A freshly initialised network on `device` for the cues `ablation` leaves (its input
    /// width, [`point_widths`]).
    pub fn new(ablation: &Ablation, device: &Device) -> Self {
        Self {
            point: layers(&point_widths(ablation), device),
            recon: layers(&RECON_WIDTHS, device),
            head: layers(&HEAD_WIDTHS, device),
        }
    }

    /// Scores `[B]` of a batch.
    pub fn forward(&self, batch: &Batch) -> Tensor<1> {
        let [b, n, _] = batch.points.dims();
        let width = POINT_WIDTHS[POINT_WIDTHS.len() - 1];
        let features = mlp(&self.point, batch.points.clone(), true); // [B, N, 256], ≥ 0
                                                                     // Padding is set below any real feature (ReLU output ≥ 0), so it never wins the max.
        let mask: Tensor<3, Bool> = batch.padding.clone().reshape([b, n, 1]).expand([b, n, width]);
        let pooled: Tensor<2> = features.mask_fill(mask, -1.0).max_dim(1).reshape([b, width]);
        let recon = mlp(&self.recon, batch.recon.clone(), true);
        mlp(&self.head, Tensor::cat(vec![pooled, recon], 1), false).reshape([b])
    }
}
