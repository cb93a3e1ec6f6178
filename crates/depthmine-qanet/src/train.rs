//! Ranking-loss training (docs/architecture.md §5): pairs (a, b) of reconstructions in a batch whose
//! GT qualities differ by more than δ, loss ln(1 + exp(−sign(q_a − q_b)·(s_a − s_b))), Adam.

use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::activation::softplus;
use burn::tensor::{Device, Int, Tensor, TensorData};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::cues::{Ablation, RecordCues, Standardization};
use crate::model::{Batch, QaNet};
use crate::ranking::evaluate_ranking;

/// Options of [`train`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainOptions {
    /// Default 30.
    pub epochs: usize,
    /// Records per batch (all pairs within it with |Δq| > δ are used). Default 32.
    pub batch_size: usize,
    /// δ: smallest quality difference of a training pair. Default 0.02.
    pub min_quality_gap: f32,
    /// Adam learning rate. Default 1e-3.
    pub learning_rate: f64,
    /// Default 0.
    pub seed: u64,
    /// Cues left out (paper Table 3).
    pub ablation: Ablation,
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self {
            epochs: 30,
            batch_size: 32,
            min_quality_gap: 0.02,
            learning_rate: 1e-3,
            seed: 0,
            ablation: Ablation::default(),
        }
    }
}

/// One epoch's numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EpochReport {
    /// 0-based epoch.
    pub epoch: usize,
    /// Mean ranking loss over its batches.
    pub mean_loss: f64,
    /// Validation AUC (%), when a validation set is given.
    pub val_auc: Option<f64>,
}

/// A trained network with the transform it expects.
#[derive(Debug, Clone)]
pub struct Trained {
    /// The network of the best epoch.
    pub model: QaNet,
    /// The cue standardisation fitted on the training set.
    pub standardization: Standardization,
    /// The cues it was trained without.
    pub ablation: Ablation,
    /// Every epoch.
    pub history: Vec<EpochReport>,
}

/// Scores of `cues` under `model` (batched).
pub fn score(
    model: &QaNet,
    cues: &[RecordCues],
    standardization: &Standardization,
    ablation: &Ablation,
    device: &Device,
) -> Result<Vec<f64>, ReadBackError> {
    let mut out = Vec::with_capacity(cues.len());
    for chunk in cues.chunks(256) {
        let refs: Vec<&RecordCues> = chunk.iter().collect();
        let s = model.forward(&Batch::new(&refs, standardization, ablation, device));
        out.extend(read_back(s.into_data())?.into_iter().map(f64::from));
    }
    Ok(out)
}

/// A tensor's values could not be read back from the device.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("reading a tensor back failed: {0}")]
pub struct ReadBackError(pub String);

/// The values of `data` as `f32`.
pub(crate) fn read_back(data: burn::tensor::TensorData) -> Result<Vec<f32>, ReadBackError> {
    data.try_to_vec::<f32>().map_err(|e| ReadBackError(format!("{e:?}")))
}

/// Trains QANet on (`train`, quality) and keeps the epoch with the best validation AUC
/// (the last epoch without a validation set). Deterministic per seed.
pub fn train(
    train: &[(RecordCues, f32)],
    validation: Option<&[(RecordCues, f32)]>,
    options: &TrainOptions,
    device: &Device,
    mut on_epoch: impl FnMut(&EpochReport),
) -> Result<Trained, ReadBackError> {
    device.seed(options.seed);
    let cues: Vec<RecordCues> = train.iter().map(|(c, _)| c.clone()).collect();
    let standardization = Standardization::fit(&cues);
    let mut model = QaNet::new(device);
    let mut optim: ModuleOptimizer = AdamConfig::new().init();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut order: Vec<usize> = (0..train.len()).collect();
    let mut best = depthmine_dataset::BestEpoch::new(depthmine_dataset::Goal::Maximize);
    let mut history = Vec::new();
    for epoch in 0..options.epochs {
        order.shuffle(&mut rng);
        let (mut loss_sum, mut batches) = (0.0, 0usize);
        for chunk in order.chunks(options.batch_size.max(2)) {
            let (mut ia, mut ib, mut sign) = (Vec::new(), Vec::new(), Vec::new());
            for a in 0..chunk.len() {
                for b in a + 1..chunk.len() {
                    let d = train[chunk[a]].1 - train[chunk[b]].1;
                    if d.abs() > options.min_quality_gap {
                        ia.push(a as i64);
                        ib.push(b as i64);
                        sign.push(d.signum());
                    }
                }
            }
            if ia.is_empty() {
                continue;
            }
            let refs: Vec<&RecordCues> = chunk.iter().map(|&i| &train[i].0).collect();
            let scores = model.forward(&Batch::new(&refs, &standardization, &options.ablation, device));
            let n = ia.len();
            let idx = |v: Vec<i64>| Tensor::<1, Int>::from_data(TensorData::new(v, [n]), device);
            let sa = scores.clone().select(0, idx(ia));
            let sb = scores.select(0, idx(ib));
            let sg = Tensor::<1>::from_data(TensorData::new(sign, [n]), device);
            let loss = softplus(-(sg * (sa - sb)), 1.0).mean();
            loss_sum += f64::from(loss.clone().into_scalar::<f32>());
            batches += 1;
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(options.learning_rate, model, grads);
        }
        let val_auc = validation.map(|v| {
            let vc: Vec<RecordCues> = v.iter().map(|(c, _)| c.clone()).collect();
            let q: Vec<f64> = v.iter().map(|(_, q)| f64::from(*q)).collect();
            let scores = score(&model, &vc, &standardization, &options.ablation, device)?;
            Ok::<f64, ReadBackError>(evaluate_ranking(&scores, &q).auc)
        });
        let val_auc = val_auc.transpose()?;
        let report = EpochReport {
            epoch,
            mean_loss: loss_sum / batches.max(1) as f64,
            val_auc,
        };
        on_epoch(&report);
        history.push(report);
        best.offer(epoch, val_auc, || model.clone());
    }
    let model = best.into_model_or(model);
    Ok(Trained {
        model,
        standardization,
        ablation: options.ablation,
        history,
    })
}
