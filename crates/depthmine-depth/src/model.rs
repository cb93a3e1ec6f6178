//! The hourglass network of Chen et al. 2016 ("Single-Image Depth Perception in the Wild"):
//! nested encoder-decoder, each level a skip branch beside a lower branch (max-pool ↓, the
//! next level, nearest ↑), the two added. Blocks are residual 3×3 conv + GroupNorm + ReLU
//! (GroupNorm, unlike BatchNorm, behaves the same in training and inference and with batch 1).
//! Width and depth are configurable so a small network trains on a CPU.
//!
//! Beyond Chen et al.: the stem may also see each pixel's row (`row_channel`, CoordConv, Liu et
//! al. 2018). A convolution is translation-invariant, so without it the network can learn "lower
//! in the image is closer" only from the zero padding at the borders, yet that one cue alone
//! beats every network trained here on the real RGB-D frames (docs/benchmarks.md, Table 1 on
//! real footage). Only the row: the training flips are horizontal, so a column carries nothing.
//!
//! The row channel gives the network the means to learn that cue, not a start from it. With a
//! few hundred mined images it does not get there, so the output may also start as the rule
//! itself (`row_prior`): a learned gain times "higher in the image is farther" is added to the
//! head, whose weights start at zero. The untrained network then orders every pair of points on
//! different rows as "the lower point is closer" does, and training moves away from the rule only
//! where the mined pairs disagree with it. Measured (docs/benchmarks.md, Table 1): it helps
//! networks trained on renders and hurts those trained on the real videos here, whose mined
//! pairs contradict the rule more often than the real test frames do, so it is off by default.

use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::Initializer;
use burn::nn::{GroupNorm, GroupNormConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

/// Size of the network. Input sides must be multiples of 2^depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct HourglassConfig {
    /// Channels of the top level (doubling per level, at most 4×). Default 16.
    pub width: usize,
    /// Levels of nesting. Default 4.
    pub depth: usize,
    /// The stem also sees each pixel's row, −0.5 (top) to 0.5 (bottom). Default true; model
    /// files written before it existed say nothing and load as false.
    #[serde(default)]
    pub row_channel: bool,
    /// The output starts as "the lower point is closer" ([`ROW_PRIOR_INITIAL_GAIN`] times
    /// "higher is farther", a learned gain) and the head starts at zero. Default false; model
    /// files written before it existed say nothing and load as false.
    #[serde(default)]
    pub row_prior: bool,
}

/// The row prior's gain before training: the output difference between the top and the bottom
/// row. 1 keeps the ranking loss of a pair 0.3 of the height apart at ln(1 + e^−0.3) ≈ 0.55, far
/// from saturated, so the loss can still move the gain either way.
pub const ROW_PRIOR_INITIAL_GAIN: f32 = 1.0;

impl Default for HourglassConfig {
    fn default() -> Self {
        Self {
            width: 16,
            depth: 4,
            row_channel: true,
            row_prior: false,
        }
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
    /// Whether [`Hourglass::forward`] appends the row channel (a constant, not a parameter).
    row_channel: bool,
    /// The row prior's learned gain (`[1]`), when the configuration asks for it.
    row_prior_gain: Option<Param<Tensor<1>>>,
}

/// `[batch, 1, height, width]`: each pixel centre's row, (y + 0.5) / height − 0.5.
fn row_coordinates(batch: usize, height: usize, width: usize, device: &Device) -> Tensor<4> {
    let rows: Vec<f32> = (0..height)
        .flat_map(|y| std::iter::repeat_n((y as f32 + 0.5) / height as f32 - 0.5, width))
        .collect();
    Tensor::<4>::from_data(TensorData::new(rows, [1, 1, height, width]), device).repeat_dim(0, batch)
}

impl Hourglass {
    /// A freshly initialised network of `config` on `device`.
    pub fn new(config: &HourglassConfig, device: &Device) -> Self {
        let c = |l| config.channels(l);
        Self {
            stem: Block::new(3 + usize::from(config.row_channel), c(0), device),
            skip: (0..config.depth).map(|l| Block::new(c(l), c(l), device)).collect(),
            down: (0..config.depth).map(|l| Block::new(c(l), c(l + 1), device)).collect(),
            bottom: Block::new(c(config.depth), c(config.depth), device),
            up: (0..config.depth).map(|l| Block::new(c(l + 1), c(l), device)).collect(),
            head: {
                let head = Conv2dConfig::new([c(0), 1], [3, 3]).with_padding(PaddingConfig2d::Same);
                // With the prior the untrained output is the prior alone.
                if config.row_prior {
                    head.with_initializer(Initializer::Zeros)
                } else {
                    head
                }
                .init(device)
            },
            pool: MaxPool2dConfig::new([2, 2]).init(),
            row_channel: config.row_channel,
            row_prior_gain: config.row_prior.then(|| {
                Param::from_tensor(Tensor::<1>::from_data(
                    TensorData::new(vec![ROW_PRIOR_INITIAL_GAIN], [1]),
                    device,
                ))
            }),
        }
    }

    /// The row prior's learned gain (output difference from the top row to the bottom one), or
    /// `None` without the prior.
    pub fn row_prior_gain(&self) -> Option<f32> {
        let gain = self.row_prior_gain.as_ref()?.val().into_data();
        gain.try_to_vec::<f32>().ok()?.first().copied()
    }

    /// `[B, 3, H, W]` images in [0, 1] → `[B, 1, H, W]` depth-like values (larger = farther).
    pub fn forward(&self, images: Tensor<4>) -> Tensor<4> {
        // Centre the input: the network sees roughly zero-mean pixels.
        let mut x = images - 0.5;
        let [b, _, h, w] = x.dims();
        let rows = (self.row_channel || self.row_prior_gain.is_some()).then(|| row_coordinates(b, h, w, &x.device()));
        if let (true, Some(rows)) = (self.row_channel, &rows) {
            x = Tensor::cat(vec![x, rows.clone()], 1);
        }
        let mut x = self.stem.forward(x);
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
        let out = self.head.forward(x);
        match (&self.row_prior_gain, rows) {
            // Rows run from −0.5 (top) to 0.5 (bottom): higher in the image is farther.
            (Some(gain), Some(rows)) => out - rows * gain.val().reshape([1, 1, 1, 1]),
            _ => out,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(t: Tensor<4>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().expect("f32")
    }

    #[test]
    fn row_coordinates_run_from_top_to_bottom_and_are_constant_along_a_row() {
        let device = crate::cpu_device(false);
        let v = values(row_coordinates(2, 4, 3, &device));
        let expected: Vec<f32> = [-0.375f32, -0.125, 0.125, 0.375].iter().flat_map(|&r| [r; 3]).collect();
        assert_eq!(v[..12], expected[..]);
        assert_eq!(v[12..], expected[..], "every image of the batch gets the same rows");
    }

    /// Output at column 16 of rows 48 and 80 of a uniform 128×32 image: both rows lie farther
    /// from the top and bottom borders than the network sees, so without the row channel the two
    /// are computed from identical inputs.
    fn interior_rows(row_channel: bool) -> (f32, f32) {
        let device = crate::cpu_device(false);
        let config = HourglassConfig {
            width: 8,
            depth: 2,
            row_channel,
            row_prior: false,
        };
        let net = Hourglass::new(&config, &device);
        let grey = Tensor::<4>::from_data(TensorData::new(vec![0.3f32; 3 * 128 * 32], [1, 3, 128, 32]), &device);
        let out = values(net.forward(grey));
        (out[48 * 32 + 16], out[80 * 32 + 16])
    }

    #[test]
    fn only_the_row_channel_lets_a_uniform_image_vary_with_the_row() {
        let (a, b) = interior_rows(false);
        assert_eq!(a, b, "a convolution alone cannot tell these rows apart");
        let (a, b) = interior_rows(true);
        assert!((a - b).abs() > 1e-6, "rows 48 and 80 gave {a} and {b}");
    }

    #[test]
    fn an_untrained_row_prior_network_is_the_lower_is_closer_rule() {
        let device = crate::cpu_device(false);
        let config = HourglassConfig {
            width: 8,
            depth: 2,
            row_channel: true,
            row_prior: true,
        };
        let net = Hourglass::new(&config, &device);
        // A textured image: without the prior the network's output would vary with it.
        let (h, w) = (32usize, 24usize);
        let pixels: Vec<f32> = (0..3 * h * w).map(|i| ((i * 37) % 101) as f32 / 100.0).collect();
        let image = Tensor::<4>::from_data(TensorData::new(pixels, [1, 3, h, w]), &device);
        let out = values(net.forward(image.clone()));
        for y in 0..h {
            for x in 0..w {
                assert_eq!(out[y * w + x], out[y * w], "row {y} is not constant");
            }
            if y > 0 {
                // Larger is farther: every higher row is farther than every lower one.
                assert!(out[(y - 1) * w] > out[y * w], "row {} ≤ row {y}", y - 1);
            }
        }
        // And without the prior the same network is not (rows vary along their length).
        let plain = Hourglass::new(
            &HourglassConfig {
                row_prior: false,
                ..config
            },
            &device,
        );
        let out = values(plain.forward(image));
        assert!((0..w).any(|x| out[x] != out[0]));
    }
}
