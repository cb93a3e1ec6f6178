//! QANet scores of reconstruction records, with the shipped model or a model file, by the
//! same fixed-order CPU scorer as `depthmine qanet score` (so the same bits).

use std::path::PathBuf;

use depthmine_dataset::ReconstructionRecord;
use depthmine_qanet::{default_device, LoadedModel};
use pyo3::prelude::*;

use crate::error;

/// A loaded QANet model.
#[pyclass(name = "QaNetModel", module = "depthmine._native", frozen)]
pub struct QaNetModel {
    model: LoadedModel,
}

#[pymethods]
impl QaNetModel {
    /// The model shipped inside depthmine (`models/qanet-default.json`).
    #[staticmethod]
    fn shipped() -> PyResult<Self> {
        let model = depthmine_qanet::shipped_model(&default_device(false)).map_err(error)?;
        Ok(Self { model })
    }

    /// A model file written by `depthmine qanet train`.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let model = depthmine_qanet::model_file::load(&path, &default_device(false)).map_err(error)?;
        Ok(Self { model })
    }

    /// SHA-256 of the model file (what `run.json` and every mined record name).
    #[getter]
    fn sha256(&self) -> String {
        self.model.sha256.clone()
    }

    /// Scores of records given as JSON texts (lines of a `qanet build-set` file, or
    /// `TwoViewResult.record`), each on at most `max_points` of its points.
    #[pyo3(signature = (records, max_points=depthmine_qanet::MAX_POINTS))]
    fn score(&self, py: Python<'_>, records: Vec<String>, max_points: usize) -> PyResult<Vec<f64>> {
        let parsed = records
            .iter()
            .enumerate()
            .map(|(k, text)| {
                let r: ReconstructionRecord =
                    serde_json::from_str(text).map_err(|e| error(format!("record {k}: {e}")))?;
                if let Some(problem) = r.cue_problem() {
                    return Err(error(format!("record {k} {problem}")));
                }
                Ok(r)
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok(py.detach(|| self.model.score_records_capped(&parsed, max_points.max(1))))
    }
}
