//! QANet with the device it runs on, as the miner uses it: scores reconstructions in batches.

use depthmine_dataset::ReconstructionRecord;
use depthmine_qanet::{Device, LoadedModel};

/// A loaded QANet model and its device.
pub struct Scorer {
    /// The model.
    pub model: LoadedModel,
    /// Where it runs.
    pub device: Device,
}

impl Scorer {
    /// A scorer of `model` on `device`.
    pub fn new(model: LoadedModel, device: Device) -> Self {
        Self { model, device }
    }

    /// SHA-256 of the model file (recorded with every image and in `run.json`).
    pub fn model_sha256(&self) -> &str {
        &self.model.sha256
    }

    /// One score per record, in order (higher is better; τ applies to it).
    pub fn score(&self, records: &[ReconstructionRecord]) -> Vec<f64> {
        self.model.score_records(records)
    }
}
