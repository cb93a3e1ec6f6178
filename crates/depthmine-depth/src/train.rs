//! Training the hourglass on relative-depth samples: seeded shuffles and augmentation, Adam,
//! validation WHDR after every epoch, the best epoch kept, an epoch or a time budget.

use std::time::Instant;

use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::augment::{augment_sample, AugmentOptions, PreparedSample};
use crate::data::Sample;
use crate::error::DepthError;
use crate::loss::{pixel, ranking_loss, PairIndices};
use crate::model::{Hourglass, HourglassConfig, InputSize};
use crate::model_file::DepthModel;
use crate::whdr::{whdr, WhdrReport};
use depthmine_dataset::{BestEpoch, Goal};

/// Options of [`train`].
#[derive(Debug, Clone, Serialize)]
pub struct DepthTrainOptions {
    /// Training size, multiples of 2^depth. Default 128 × 96.
    pub size: InputSize,
    /// The network's width and depth.
    pub network: HourglassConfig,
    /// Default 10.
    pub epochs: usize,
    /// Stop after this many seconds even if epochs remain. Default none.
    pub time_budget_s: Option<f64>,
    /// Images per step. Default 8.
    pub batch_size: usize,
    /// Pairs per image per step (a seeded subset). Default 200.
    pub pairs_per_image: usize,
    /// Adam learning rate. Default 1e-3.
    pub learning_rate: f64,
    /// Seed of the shuffles, augmentation and initialisation. Default 0.
    pub seed: u64,
    /// Augmentation of the training images.
    #[serde(skip)]
    pub augment: AugmentOptions,
}

impl Default for DepthTrainOptions {
    fn default() -> Self {
        Self {
            size: InputSize { width: 128, height: 96 },
            network: HourglassConfig::default(),
            epochs: 10,
            time_budget_s: None,
            batch_size: 8,
            pairs_per_image: 200,
            learning_rate: 1e-3,
            seed: 0,
            augment: AugmentOptions::default(),
        }
    }
}

impl DepthTrainOptions {
    /// Checks the options.
    pub fn validate(&self) -> Result<(), DepthError> {
        self.network.validate()?;
        let m = 1 << self.network.depth;
        let InputSize { width, height } = self.size;
        if !height.is_multiple_of(m) || !width.is_multiple_of(m) || height == 0 || width == 0 {
            return Err(DepthError::Options(format!(
                "size {}×{} must be multiples of {m} (2^depth)",
                height, width
            )));
        }
        if self.batch_size == 0 || self.epochs == 0 {
            return Err(DepthError::Options("batch size and epochs must be ≥ 1".into()));
        }
        Ok(())
    }
}

/// What one epoch did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EpochReport {
    /// 0-based epoch.
    pub epoch: usize,
    /// Mean ranking loss over its steps.
    pub mean_loss: f64,
    /// Optimiser steps.
    pub steps: usize,
    /// WHDR on the validation set, % (`None` without one).
    pub val_whdr: Option<f64>,
    /// Seconds since training started.
    pub seconds: f64,
}

/// A trained network and its history.
pub struct TrainedDepth {
    /// The model of the best epoch.
    pub model: DepthModel,
    /// Every epoch.
    pub history: Vec<EpochReport>,
}

fn open_image(sample: &Sample) -> Result<image::RgbImage, DepthError> {
    image::open(&sample.image)
        .map(|i| i.to_rgb8())
        .map_err(|e| DepthError::Image {
            path: sample.image.clone(),
            message: e.to_string(),
        })
}

fn to_tensor(batch: &[PreparedSample], device: &Device) -> Tensor<4> {
    let (h, w) = (batch[0].height, batch[0].width);
    let mut data = Vec::with_capacity(batch.len() * 3 * h * w);
    for s in batch {
        data.extend_from_slice(&s.rgb);
    }
    Tensor::from_data(TensorData::new(data, [batch.len(), 3, h, w]), device)
}

fn pair_indices(batch: &[PreparedSample]) -> PairIndices {
    let mut p = PairIndices::default();
    for (b, s) in batch.iter().enumerate() {
        let base = (b * s.height * s.width) as i64;
        let at = |y: f32, x: f32| base + (pixel(y, s.height) * s.width + pixel(x, s.width)) as i64;
        for q in &s.pairs {
            p.a.push(at(q.y_a, q.x_a));
            p.b.push(at(q.y_b, q.x_b));
            p.relation.push(f32::from(q.relation));
        }
    }
    p
}

/// A predicted depth map (relative: only the order of its values means something).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMap {
    /// Row-major, `size.width × size.height` values.
    pub depth: Vec<f32>,
    /// The model's input size.
    pub size: InputSize,
}

/// A tensor's values, or why they could not be read back.
fn read_back<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>, DepthError> {
    t.into_data()
        .try_to_vec::<f32>()
        .map_err(|e| DepthError::ReadBack(format!("{e:?}")))
}

/// The network's output for one image at the model's size.
pub fn predict(model: &DepthModel, image: &image::RgbImage, device: &Device) -> Result<DepthMap, DepthError> {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let prepared = augment_sample(image, &[], model.size, &AugmentOptions::none(), &mut rng);
    let out = model.net.forward(to_tensor(&[prepared], device));
    Ok(DepthMap {
        depth: read_back(out)?,
        size: model.size,
    })
}

/// WHDR of `net` on `samples` (no augmentation).
pub fn evaluate(
    net: &Hourglass,
    size: InputSize,
    samples: &[Sample],
    device: &Device,
) -> Result<WhdrReport, DepthError> {
    let InputSize { width: w, height: h } = size;
    let mut reports = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for chunk in samples.chunks(8) {
        let prepared: Vec<PreparedSample> = chunk
            .iter()
            .map(|s| {
                Ok(augment_sample(
                    &open_image(s)?,
                    &s.pairs,
                    size,
                    &AugmentOptions::none(),
                    &mut rng,
                ))
            })
            .collect::<Result<_, DepthError>>()?;
        let out = read_back(net.forward(to_tensor(&prepared, device)))?;
        for (k, p) in prepared.iter().enumerate() {
            reports.push(whdr(&out[k * h * w..(k + 1) * h * w], w, h, &p.pairs));
        }
    }
    Ok(WhdrReport::merge(&reports))
}

/// Trains on `train` (validating on `validation` after each epoch and keeping the best epoch),
/// starting from `start` when given (resume). Deterministic per seed.
pub fn train(
    train_set: &[Sample],
    validation: &[Sample],
    options: &DepthTrainOptions,
    start: Option<DepthModel>,
    device: &Device,
    mut on_step: impl FnMut(usize, f64),
    mut on_epoch: impl FnMut(&EpochReport, &DepthModel),
) -> Result<TrainedDepth, DepthError> {
    options.validate()?;
    if train_set.is_empty() {
        return Err(DepthError::Options("no training samples".into()));
    }
    device.seed(options.seed);
    let mut net = match start {
        Some(m) => m.net,
        None => Hourglass::new(&options.network, device),
    };
    let mut optim = AdamConfig::new().init();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let start_time = Instant::now();
    let mut history = Vec::new();
    let mut best = BestEpoch::new(Goal::Minimize);
    let mut order: Vec<usize> = (0..train_set.len()).collect();
    let mut step = 0;
    let wrap = |net: Hourglass, history: &[EpochReport]| DepthModel {
        net,
        config: options.network,
        size: options.size,
        training: serde_json::json!({ "options": options, "history": history }),
    };
    'epochs: for epoch in 0..options.epochs {
        order.shuffle(&mut rng);
        let (mut loss_sum, mut steps) = (0.0, 0);
        for chunk in order.chunks(options.batch_size) {
            let batch = training_batch(chunk.iter().map(|&i| &train_set[i]), options, &mut rng)?;
            let idx = pair_indices(&batch);
            if idx.is_empty() {
                continue;
            }
            let loss = ranking_loss(net.forward(to_tensor(&batch, device)), &idx);
            let value = f64::from(loss.clone().into_scalar::<f32>());
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optim.step(options.learning_rate, net, grads);
            loss_sum += value;
            steps += 1;
            step += 1;
            on_step(step, value);
            if options
                .time_budget_s
                .is_some_and(|b| start_time.elapsed().as_secs_f64() > b)
            {
                history.push(epoch_report(
                    epoch, loss_sum, steps, &net, validation, options, device, start_time,
                )?);
                best.offer(epoch, history[history.len() - 1].val_whdr, || net.clone());
                on_epoch(&history[history.len() - 1], &wrap(net.clone(), &history));
                break 'epochs;
            }
        }
        history.push(epoch_report(
            epoch, loss_sum, steps, &net, validation, options, device, start_time,
        )?);
        best.offer(epoch, history[history.len() - 1].val_whdr, || net.clone());
        on_epoch(&history[history.len() - 1], &wrap(net.clone(), &history));
    }
    let net = best.into_model_or(net);
    Ok(TrainedDepth {
        model: wrap(net, &history),
        history,
    })
}

#[allow(clippy::too_many_arguments)]
fn epoch_report(
    epoch: usize,
    loss_sum: f64,
    steps: usize,
    net: &Hourglass,
    validation: &[Sample],
    options: &DepthTrainOptions,
    device: &Device,
    start: Instant,
) -> Result<EpochReport, DepthError> {
    let val_whdr = if validation.is_empty() {
        None
    } else {
        Some(evaluate(net, options.size, validation, device)?.whdr)
    };
    Ok(EpochReport {
        epoch,
        mean_loss: loss_sum / steps.max(1) as f64,
        steps,
        val_whdr,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// One training batch: each sample's pairs shuffled and capped, the image augmented.
fn training_batch<'a>(
    samples: impl Iterator<Item = &'a Sample>,
    options: &DepthTrainOptions,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<PreparedSample>, DepthError> {
    samples
        .map(|s| {
            let mut pairs = s.pairs.clone();
            pairs.shuffle(rng);
            pairs.truncate(options.pairs_per_image);
            Ok(augment_sample(
                &open_image(s)?,
                &pairs,
                options.size,
                &options.augment,
                rng,
            ))
        })
        .collect()
}
