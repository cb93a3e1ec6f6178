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
    /// Weight of a pseudo-labelled batch's loss ([`train_with_pseudo`]). Default 1.
    #[serde(default = "default_pseudo_weight")]
    pub pseudo_weight: f64,
    /// δ of pseudo-labelled pairs (their labels are noisier than GT). Default 0.05.
    #[serde(default = "default_pseudo_min_gap")]
    pub pseudo_min_gap: f32,
    /// Compare GT examples only with examples of their own group (their sequence, in
    /// [`train_grouped`]): each batch holds one group's examples, so the network learns to rank
    /// reconstructions of one scene and never the level of one scene against another's.
    /// Default false (batches mix sequences, as the paper's).
    #[serde(default)]
    pub pairs_within_group: bool,
}

fn default_pseudo_weight() -> f64 {
    1.0
}

fn default_pseudo_min_gap() -> f32 {
    0.05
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
            pseudo_weight: default_pseudo_weight(),
            pseudo_min_gap: default_pseudo_min_gap(),
            pairs_within_group: false,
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

/// A reconstruction without GT trained on a stand-in label (issue #15: its
/// cross-reconstruction consistency on unlabelled real video). It is ranked only against the
/// other pseudo-labelled examples of its `group` (its video: agreement is a video's own
/// scale), never against GT-labelled ones.
#[derive(Debug, Clone)]
pub struct PseudoExample {
    /// Its cues.
    pub cues: RecordCues,
    /// The stand-in quality (0–1).
    pub label: f32,
    /// Examples are compared within a group only.
    pub group: usize,
}

/// Trains QANet on (`train`, quality) and keeps the epoch with the best validation AUC
/// (the last epoch without a validation set). Deterministic per seed.
pub fn train(
    train: &[(RecordCues, f32)],
    validation: Option<&[(RecordCues, f32)]>,
    options: &TrainOptions,
    device: &Device,
    on_epoch: impl FnMut(&EpochReport),
) -> Result<Trained, ReadBackError> {
    train_with_pseudo(train, &[], validation, options, device, on_epoch)
}

/// One batch: indices into the GT examples or into the pseudo-labelled ones.
enum BatchOf {
    Gt(Vec<usize>),
    Pseudo(Vec<usize>),
}

/// Example indices by group.
type Groups = std::collections::BTreeMap<usize, Vec<usize>>;

/// The indices of the examples of each group, `group_of` giving each example's group.
fn members_by_group(group_of: impl Iterator<Item = usize>) -> Groups {
    let mut groups = Groups::new();
    for (i, g) in group_of.enumerate() {
        groups.entry(g).or_default().push(i);
    }
    groups
}

/// Batches of one group each: every group's members shuffled, then cut into batches.
fn group_batches(
    groups: &mut Groups,
    batch_size: usize,
    rng: &mut ChaCha8Rng,
    batch: fn(Vec<usize>) -> BatchOf,
) -> Vec<BatchOf> {
    let mut out = Vec::new();
    for members in groups.values_mut() {
        members.shuffle(rng);
        out.extend(members.chunks(batch_size).map(|c| batch(c.to_vec())));
    }
    out
}

/// [`train`] with pseudo-labelled examples beside the GT ones: each epoch has the GT batches
/// (as [`train`]) and batches of one group's pseudo-labelled examples each, in a shuffled order;
/// a pseudo batch's loss is weighted by [`TrainOptions::pseudo_weight`] and its pairs need a
/// label gap above [`TrainOptions::pseudo_min_gap`]. The cue standardisation and the
/// validation (hence the epoch kept) are the GT examples' only. Without pseudo examples this is
/// exactly [`train`] (the same random stream).
pub fn train_with_pseudo(
    train: &[(RecordCues, f32)],
    pseudo: &[PseudoExample],
    validation: Option<&[(RecordCues, f32)]>,
    options: &TrainOptions,
    device: &Device,
    on_epoch: impl FnMut(&EpochReport),
) -> Result<Trained, ReadBackError> {
    train_grouped(train, &[], pseudo, validation, options, device, on_epoch)
}

/// [`train_with_pseudo`] with each GT example's group (`train_groups[i]`, e.g. its sequence),
/// used when [`TrainOptions::pairs_within_group`] is set (empty: one group).
pub fn train_grouped(
    train: &[(RecordCues, f32)],
    train_groups: &[usize],
    pseudo: &[PseudoExample],
    validation: Option<&[(RecordCues, f32)]>,
    options: &TrainOptions,
    device: &Device,
    mut on_epoch: impl FnMut(&EpochReport),
) -> Result<Trained, ReadBackError> {
    let mut gt_groups = if options.pairs_within_group && train_groups.len() == train.len() {
        members_by_group(train_groups.iter().copied())
    } else {
        Groups::new()
    };
    device.seed(options.seed);
    let cues: Vec<RecordCues> = train.iter().map(|(c, _)| c.clone()).collect();
    let standardization = Standardization::fit(&cues);
    let mut model = QaNet::new(&options.ablation, device);
    let mut optim: ModuleOptimizer = AdamConfig::new().init();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut order: Vec<usize> = (0..train.len()).collect();
    let mut groups = members_by_group(pseudo.iter().map(|p| p.group));
    let batch_size = options.batch_size.max(2);
    let mut best = depthmine_dataset::BestEpoch::new(depthmine_dataset::Goal::Maximize);
    let mut history = Vec::new();
    for epoch in 0..options.epochs {
        order.shuffle(&mut rng);
        let mut batches: Vec<BatchOf> = if gt_groups.is_empty() {
            order.chunks(batch_size).map(|c| BatchOf::Gt(c.to_vec())).collect()
        } else {
            let mut within = group_batches(&mut gt_groups, batch_size, &mut rng, BatchOf::Gt);
            within.shuffle(&mut rng);
            within
        };
        if !groups.is_empty() {
            batches.extend(group_batches(&mut groups, batch_size, &mut rng, BatchOf::Pseudo));
            batches.shuffle(&mut rng);
        }
        let (mut loss_sum, mut weight_sum) = (0.0, 0.0);
        for batch in &batches {
            let (refs, labels, min_gap, weight): (Vec<&RecordCues>, Vec<f32>, f32, f64) = match batch {
                BatchOf::Gt(ix) => (
                    ix.iter().map(|&i| &train[i].0).collect(),
                    ix.iter().map(|&i| train[i].1).collect(),
                    options.min_quality_gap,
                    1.0,
                ),
                BatchOf::Pseudo(ix) => (
                    ix.iter().map(|&i| &pseudo[i].cues).collect(),
                    ix.iter().map(|&i| pseudo[i].label).collect(),
                    options.pseudo_min_gap,
                    options.pseudo_weight,
                ),
            };
            let Some((ia, ib, sign)) = ranking_pairs(&labels, min_gap) else {
                continue;
            };
            let scores = model.forward(&Batch::new(&refs, &standardization, &options.ablation, device));
            let n = ia.len();
            let idx = |v: Vec<i64>| Tensor::<1, Int>::from_data(TensorData::new(v, [n]), device);
            let sa = scores.clone().select(0, idx(ia));
            let sb = scores.select(0, idx(ib));
            let sg = Tensor::<1>::from_data(TensorData::new(sign, [n]), device);
            let loss = softplus(-(sg * (sa - sb)), 1.0).mean();
            loss_sum += weight * f64::from(loss.clone().into_scalar::<f32>());
            weight_sum += weight;
            let loss = if weight == 1.0 { loss } else { loss * weight as f32 };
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
            mean_loss: if weight_sum > 0.0 { loss_sum / weight_sum } else { 0.0 },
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

/// The pairs (a, b) of a batch whose labels differ by more than `min_gap`, with the sign of
/// `label_a − label_b`; `None` when there is none.
fn ranking_pairs(labels: &[f32], min_gap: f32) -> Option<(Vec<i64>, Vec<i64>, Vec<f32>)> {
    let (mut ia, mut ib, mut sign) = (Vec::new(), Vec::new(), Vec::new());
    for a in 0..labels.len() {
        for b in a + 1..labels.len() {
            let d = labels[a] - labels[b];
            if d.abs() > min_gap {
                ia.push(a as i64);
                ib.push(b as i64);
                sign.push(d.signum());
            }
        }
    }
    (!ia.is_empty()).then_some((ia, ib, sign))
}
