//! The hourglass network of Chen et al. 2016 ("Single-Image Depth Perception in the Wild"):
//! nested encoder-decoder, each level a skip branch beside a lower branch (max-pool ↓, the
//! next level, nearest ↑), the two added. Blocks are residual 3×3 conv + GroupNorm + ReLU
//! (GroupNorm, unlike BatchNorm, behaves the same in training and inference and with batch 1).
//! Width and depth are configurable so a small network trains on a CPU.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{GroupNorm, GroupNormConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

/// Size of the network. Input sides must be multiples of 2^depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct HourglassConfig {
    /// Channels of the top level (doubling per level, at most 4×). Default 16.
    pub width: usize,
    /// Levels of nesting. Default 4.
    pub depth: usize,
}

impl Default for HourglassConfig {
    fn default() -> Self {
        Self { width: 16, depth: 4 }
    }
}

/// The network's input size, pixels: images are resized to it (each side a multiple of
/// 2^depth).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputSize {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

impl std::fmt::Display for InputSize {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}×{}", self.width, self.height)
    }
}

impl HourglassConfig {
    /// Channels at level `level` (0 is the top): the width, doubling per level up to 4×.
    pub fn channels(&self, level: usize) -> usize {
        self.width << level.min(2)
    }

    /// Checks the width and depth ([`crate::DepthError::Options`] says what is wrong).
    pub fn validate(&self) -> Result<(), crate::error::DepthError> {
        if self.width == 0 || !self.width.is_multiple_of(4) || self.width > 256 {
            return Err(crate::error::DepthError::Options(format!(
                "width {} must be a positive multiple of 4 up to 256",
                self.width
            )));
        }
        if !(1..=6).contains(&self.depth) {
            return Err(crate::error::DepthError::Options(format!(
                "depth {} must be 1..=6",
                self.depth
            )));
        }
        Ok(())
    }

    /// The largest multiple of 2^depth not above `side` (at least 2^depth).
    pub fn fit_side(&self, side: usize) -> usize {
        let m = 1 << self.depth;
        (side / m).max(1) * m
    }
}

/// 3×3 conv → GroupNorm → ReLU, plus a 1×1 projection of the input when the width changes.
#[derive(Module, Debug)]
pub struct Block {
    conv: Conv2d,
    norm: GroupNorm,
    project: Option<Conv2d>,
}

impl Block {
    fn new(c_in: usize, c_out: usize, device: &Device) -> Self {
        Self {
            conv: Conv2dConfig::new([c_in, c_out], [3, 3])
                .with_padding(PaddingConfig2d::Same)
                .init(device),
            norm: GroupNormConfig::new(4.min(c_out), c_out).init(device),
            project: (c_in != c_out).then(|| Conv2dConfig::new([c_in, c_out], [1, 1]).init(device)),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = relu(self.norm.forward(self.conv.forward(x.clone())));
        let skip = match &self.project {
            Some(p) => p.forward(x),
            None => x,
        };
        y + skip
    }
}

/// The hourglass network (Chen et al. 2016): one depth-like value per pixel, larger is farther.
#[derive(Module, Debug)]
pub struct Hourglass {
    stem: Block,
    skip: Vec<Block>,
    down: Vec<Block>,
    bottom: Block,
    up: Vec<Block>,
    head: Conv2d,
    pool: MaxPool2d,
}

impl Hourglass {
    /// A freshly initialised network of `config` on `device`.
    pub fn new(config: &HourglassConfig, device: &Device) -> Self {
        let c = |l| config.channels(l);
        Self {
            stem: Block::new(3, c(0), device),
            skip: (0..config.depth).map(|l| Block::new(c(l), c(l), device)).collect(),
            down: (0..config.depth).map(|l| Block::new(c(l), c(l + 1), device)).collect(),
            bottom: Block::new(c(config.depth), c(config.depth), device),
            up: (0..config.depth).map(|l| Block::new(c(l + 1), c(l), device)).collect(),
            head: Conv2dConfig::new([c(0), 1], [3, 3])
                .with_padding(PaddingConfig2d::Same)
                .init(device),
            pool: MaxPool2dConfig::new([2, 2]).init(),
        }
    }

    /// `[B, 3, H, W]` images in [0, 1] → `[B, 1, H, W]` depth-like values (larger = farther).
    pub fn forward(&self, images: Tensor<4>) -> Tensor<4> {
        // Centre the input: the network sees roughly zero-mean pixels.
        let mut x = self.stem.forward(images - 0.5);
        let mut skips = Vec::with_capacity(self.skip.len());
        for (skip, down) in self.skip.iter().zip(&self.down) {
            skips.push(skip.forward(x.clone()));
            x = down.forward(self.pool.forward(x));
        }
        x = self.bottom.forward(x);
        for (up, skip) in self.up.iter().zip(skips).rev() {
            let [_, _, h, w] = skip.dims();
            let upsampled = interpolate(
                x,
                InterpolateOptions::new(InterpolateMode::Nearest).with_output_size([h, w]),
            );
            x = up.forward(upsampled) + skip;
        }
        self.head.forward(x)
    }
}
