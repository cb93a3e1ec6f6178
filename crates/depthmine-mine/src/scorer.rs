//! QANet with the device it runs on, as the miner uses it: scores reconstructions in batches.

use depthmine_dataset::ReconstructionRecord;
use depthmine_qanet::{Device, LoadedModel};

/// A loaded QANet model, its device, and the model file's hash (recorded with every image).
pub struct Scorer {
    /// The model.
    pub model: LoadedModel,
    /// Where it runs.
    pub device: Device,
    /// SHA-256 of the model file.
    pub model_sha256: String,
}

impl Scorer {
    /// A scorer of `model` on `device`.
    pub fn new(model: LoadedModel, device: Device) -> Self {
        let model_sha256 = model.sha256.clone();
        Self {
            model,
            device,
            model_sha256,
        }
    }

    /// One score per record, in order (higher is better; τ applies to it).
    pub fn score(&self, records: &[ReconstructionRecord]) -> Vec<f64> {
        self.model.score_records(records)
    }
}
