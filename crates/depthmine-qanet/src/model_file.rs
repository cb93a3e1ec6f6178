//! The model file: one JSON document holding the format version, the layer widths, the
//! cue standardisation and ablation (so a model is self-describing), every weight, and how
//! the model was trained.

use std::path::Path;

use burn::module::Param;
use burn::nn::Linear;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use depthmine_dataset::ReconstructionRecord;

use crate::cpu_score::{CpuQaNet, DenseLayer};
use crate::cues::{Ablation, RecordCues, Standardization, MAX_POINTS};
use crate::model::{point_widths, QaNet, HEAD_WIDTHS, RECON_WIDTHS};
use crate::train::{read_back, score, ReadBackError};

/// The `format` field of a model file.
pub const FORMAT: &str = "depthmine-qanet";
/// The model file format's version.
pub const VERSION: u32 = 1;

/// Why a model file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    /// Reading the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Its content is not a QANet model file.
    #[error("{path}: not a QANet model file: {message}")]
    Format {
        /// The file or folder.
        path: String,
        /// What is wrong.
        message: String,
    },
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct LayerFile {
    d_input: usize,
    d_output: usize,
    weight: Vec<f32>,
    bias: Vec<f32>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct ModelFile {
    format: String,
    version: u32,
    point_widths: Vec<usize>,
    recon_widths: Vec<usize>,
    head_widths: Vec<usize>,
    standardization: Standardization,
    ablation: Ablation,
    point: Vec<LayerFile>,
    recon: Vec<LayerFile>,
    head: Vec<LayerFile>,
    /// Free-form provenance: the command, data, seeds and results.
    training: serde_json::Value,
}

/// A loaded model with what it needs to score.
#[derive(Debug, Clone)]
pub struct LoadedModel {
    /// The network.
    pub model: QaNet,
    /// The cue standardisation it was trained with.
    pub standardization: Standardization,
    /// The cues it was trained without.
    pub ablation: Ablation,
    /// Provenance: the training command and history.
    pub training: serde_json::Value,
    /// SHA-256 of the model file's bytes (hex): provenance of everything scored with it.
    pub sha256: String,
    /// The same weights for fast inference without burn.
    pub cpu: CpuQaNet,
}

impl LoadedModel {
    /// Scores of `records` in one batched call (the miner's and `qanet score`'s entry point), on
    /// the CPU path ([`CpuQaNet`]).
    pub fn score_records(&self, records: &[ReconstructionRecord]) -> Vec<f64> {
        self.score_records_capped(records, MAX_POINTS)
    }

    /// As [`LoadedModel::score_records`], with at most `max_points` points per record (an
    /// evenly spaced subset in canonical order): fewer points, faster scoring.
    pub fn score_records_capped(&self, records: &[ReconstructionRecord], max_points: usize) -> Vec<f64> {
        let cues: Vec<RecordCues> = records.iter().map(|r| RecordCues::from_record(r, max_points)).collect();
        self.cpu.score(&cues, &self.standardization, &self.ablation)
    }

    /// The same scores through the burn network on `device` (the GPU backends; a check of the CPU path).
    pub fn score_records_burn(
        &self,
        records: &[ReconstructionRecord],
        device: &Device,
    ) -> Result<Vec<f64>, ReadBackError> {
        let cues: Vec<RecordCues> = records.iter().map(|r| RecordCues::from_record(r, MAX_POINTS)).collect();
        score(&self.model, &cues, &self.standardization, &self.ablation, device)
    }
}

fn layer_file(l: &Linear) -> Result<LayerFile, ReadBackError> {
    let w = l.weight.val();
    let [d_input, d_output] = w.dims();
    Ok(LayerFile {
        d_input,
        d_output,
        weight: read_back(w.into_data())?,
        bias: match &l.bias {
            Some(b) => read_back(b.val().into_data())?,
            None => Vec::new(),
        },
    })
}

/// Serialises a model to JSON.
pub fn to_json(
    model: &QaNet,
    standardization: &Standardization,
    ablation: &Ablation,
    training: serde_json::Value,
) -> Result<String, ReadBackError> {
    let file = ModelFile {
        format: FORMAT.into(),
        version: VERSION,
        point_widths: point_widths(ablation).to_vec(),
        recon_widths: RECON_WIDTHS.to_vec(),
        head_widths: HEAD_WIDTHS.to_vec(),
        standardization: standardization.clone(),
        ablation: *ablation,
        point: model.point.iter().map(layer_file).collect::<Result<_, _>>()?,
        recon: model.recon.iter().map(layer_file).collect::<Result<_, _>>()?,
        head: model.head.iter().map(layer_file).collect::<Result<_, _>>()?,
        training,
    };
    // Plain structs of numbers and strings: serialising them cannot fail.
    Ok(serde_json::to_string(&file).unwrap_or_default())
}

fn dense_layers(layers: &[LayerFile]) -> Vec<DenseLayer> {
    layers
        .iter()
        .map(|l| DenseLayer::from_row_major(l.d_input, l.d_output, &l.weight, &l.bias))
        .collect()
}

fn load_layers(
    path: &str,
    layers: &[LayerFile],
    widths: &[usize],
    device: &Device,
) -> Result<Vec<Linear>, ModelFileError> {
    let bad = |message: String| ModelFileError::Format {
        path: path.into(),
        message,
    };
    if layers.len() + 1 != widths.len() {
        return Err(bad(format!("{} layers for widths {widths:?}", layers.len())));
    }
    layers
        .iter()
        .zip(widths.windows(2))
        .map(|(l, w)| {
            if (l.d_input, l.d_output) != (w[0], w[1]) || l.weight.len() != w[0] * w[1] || l.bias.len() != w[1] {
                return Err(bad(format!(
                    "a layer is {}×{}, expected {}×{}",
                    l.d_input, l.d_output, w[0], w[1]
                )));
            }
            if !l.weight.iter().chain(&l.bias).all(|v| v.is_finite()) {
                return Err(bad("non-finite weights".into()));
            }
            Ok(Linear {
                weight: Param::from_tensor(Tensor::<2>::from_data(
                    TensorData::new(l.weight.clone(), [w[0], w[1]]),
                    device,
                )),
                bias: Some(Param::from_tensor(Tensor::<1>::from_data(
                    TensorData::new(l.bias.clone(), [w[1]]),
                    device,
                ))),
            })
        })
        .collect()
}

/// Every mean finite, every standard deviation finite and positive: a zero deviation made
/// every score NaN, and NaN ≥ τ is false, so every reconstruction was rejected silently.
fn check_standardization(s: &Standardization, origin: &str) -> Result<(), ModelFileError> {
    let bad = |message: String| ModelFileError::Format {
        path: origin.into(),
        message,
    };
    if !s.point_mean.iter().chain(&s.recon_mean).all(|m| m.is_finite()) {
        return Err(bad("a cue mean is not finite".into()));
    }
    let mut stds = s.point_std.iter().chain(&s.recon_std);
    if let Some(d) = stds.find(|d| !(d.is_finite() && **d >= MIN_STD)) {
        return Err(bad(format!(
            "a cue standard deviation is {d} (must be finite and at least {MIN_STD})"
        )));
    }
    Ok(())
}

/// The trainer never writes a deviation below 1e-3; anything under this is a broken file.
const MIN_STD: f32 = 1e-6;

/// Parses a model from JSON; `origin` names it in errors (a path, or "the shipped model").
pub fn from_json(text: &str, origin: &str, device: &Device) -> Result<LoadedModel, ModelFileError> {
    let bad = |message: String| ModelFileError::Format {
        path: origin.into(),
        message,
    };
    let file: ModelFile = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
    if file.format != FORMAT {
        return Err(bad(format!("format {:?}", file.format)));
    }
    if file.version != VERSION {
        return Err(bad(format!(
            "version {} (this depthmine reads version {VERSION})",
            file.version
        )));
    }
    // The input width follows the cues the model uses (the depth cue or not).
    let widths = point_widths(&file.ablation);
    if file.point_widths != widths || file.recon_widths != RECON_WIDTHS || file.head_widths != HEAD_WIDTHS {
        return Err(bad(format!(
            "layer widths differ from this depthmine's QANet ({:?} for a model {} the depth cue)",
            file.point_widths,
            if file.ablation.no_depth { "without" } else { "with" }
        )));
    }
    check_standardization(&file.standardization, origin)?;
    let model = QaNet {
        point: load_layers(origin, &file.point, &widths, device)?,
        recon: load_layers(origin, &file.recon, &RECON_WIDTHS, device)?,
        head: load_layers(origin, &file.head, &HEAD_WIDTHS, device)?,
    };
    let cpu = CpuQaNet {
        point: dense_layers(&file.point),
        recon: dense_layers(&file.recon),
        head: dense_layers(&file.head),
    };
    Ok(LoadedModel {
        model,
        cpu,
        standardization: file.standardization,
        ablation: file.ablation,
        training: file.training,
        sha256: depthmine_dataset::sha256_hex(text.as_bytes()),
    })
}

/// Loads a model file onto `device`.
pub fn load(path: &Path, device: &Device) -> Result<LoadedModel, ModelFileError> {
    let text = std::fs::read_to_string(path).map_err(|e| ModelFileError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    from_json(&text, &path.display().to_string(), device)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shipped::SHIPPED_MODEL_JSON;

    /// Issue #12, finding 7: a zero standard deviation scored everything NaN.
    #[test]
    fn a_zero_or_nan_standardization_is_an_error() {
        let device = crate::default_device(false);
        assert!(from_json(SHIPPED_MODEL_JSON, "shipped", &device).is_ok());
        for (field, value) in [("point_std", 0.0), ("recon_std", -1.0), ("point_mean", f64::NAN)] {
            let mut v: serde_json::Value = serde_json::from_str(SHIPPED_MODEL_JSON).unwrap();
            // serde_json writes NaN as null, which the f32 field refuses too.
            v["standardization"][field][0] = serde_json::json!(value);
            let e = from_json(&v.to_string(), "edited.json", &device)
                .expect_err(field)
                .to_string();
            assert!(e.contains("edited.json"), "{e}");
        }
    }
}
