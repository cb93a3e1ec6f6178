//! The default model shipped inside the binary: trained by `scripts/train-default-qanet.sh`
//! (command, seeds and test figures in `models/`).

use burn::tensor::Device;

use crate::model_file::{from_json, LoadedModel, ModelFileError};

/// The shipped model file.
pub const SHIPPED_MODEL_JSON: &str = include_str!("../../../models/qanet-default.json");

/// Loads the shipped model onto `device`.
pub fn shipped_model(device: &Device) -> Result<LoadedModel, ModelFileError> {
    from_json(
        SHIPPED_MODEL_JSON,
        "the shipped model (models/qanet-default.json)",
        device,
    )
}
