//! `run.json`: the options, model and version a dataset folder was mined with, so a resumed
//! run or a merge never mixes datasets made differently.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::atomic::write_atomically;
use crate::error::DatasetError;
use crate::layout::Layout;

/// The options, model and version a dataset folder was mined with (`run.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// The depthmine version that mined the folder.
    pub depthmine_version: String,
    /// SHA-256 of `options` (the miner's options as text).
    pub options_sha256: String,
    /// The options as text.
    pub options: String,
    /// SHA-256 of the QANet model.
    pub model_sha256: String,
    /// τ (`None`: unfiltered).
    pub threshold: Option<f64>,
}

impl RunInfo {
    /// Reads the folder's `run.json` (`None` when there is none).
    pub fn read(layout: &Layout) -> Result<Option<RunInfo>, DatasetError> {
        let path = layout.run_info();
        if !path.is_file() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|e| DatasetError::io(&path, e))?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| DatasetError::format(path, e.to_string()))
    }

    /// Writes it atomically.
    pub fn write(&self, layout: &Layout) -> Result<(), DatasetError> {
        let text =
            serde_json::to_string_pretty(self).map_err(|e| DatasetError::format(layout.run_info(), e.to_string()))?;
        write_atomically(&layout.run_info(), text.as_bytes())
    }

    /// Errors when `other` was mined differently (resuming or merging would mix datasets):
    /// other options, another model, or (unless `allow_version_change`) another depthmine.
    pub fn check_same(&self, other: &RunInfo, path: &Path, allow_version_change: bool) -> Result<(), DatasetError> {
        let differ = |what: &str| DatasetError::OptionsChanged {
            path: path.into(),
            message: what.into(),
        };
        if self.depthmine_version != other.depthmine_version && !allow_version_change {
            return Err(differ(&format!(
                "written by depthmine {}, this is {} (`mine --force-resume` continues such a folder)",
                self.depthmine_version, other.depthmine_version
            )));
        }
        if self.options_sha256 != other.options_sha256 {
            return Err(differ("options differ"));
        }
        if self.model_sha256 != other.model_sha256 {
            return Err(differ("QANet model differs"));
        }
        Ok(())
    }
}
