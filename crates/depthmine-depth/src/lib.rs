//! # depthmine-depth
//!
//! Training and evaluating a single-image depth network on relative-depth pairs (paper §4.2,
//! docs/architecture.md §7):
//!
//! ```text
//! YouTube3D index.csv + 5×N .npy  ─┐
//! DIW CSV (1-indexed, < / >)      ─┴─► Sample (image + pairs in [0, 1]) ─► augment (zoom, crop,
//!   rotation ±10°, flip; image and points together) ─► hourglass (burn) ─► z per pixel
//!   ─► ranking loss on the pairs ─► Adam;   z ─► WHDR
//! ```

#![warn(missing_docs)]

mod augment;
mod data;
mod error;
mod loss;
mod model;
mod model_file;
mod rules;
mod train;
mod whdr;

pub use augment::{augment_sample, AugmentOptions, PreparedSample};
pub use data::{
    annotation_pairs, parse_diw_csv, read_diw_csv, read_diw_csv_with_images, read_youtube3d_index, PointPair, Sample,
};
pub use error::DepthError;
pub use loss::{ranking_loss, ranking_loss_reference, PairIndices};
pub use model::{Hourglass, HourglassConfig, InputSize, ROW_PRIOR_INITIAL_GAIN};
pub use model_file::{load_model, model_from_bytes, save_model, save_model_noting, DepthModel};
pub use rules::{rule_whdr, DepthRule};
pub use train::{evaluate, predict, train, DepthMap, DepthTrainOptions, EpochReport, TrainedDepth};
pub use whdr::{whdr, WhdrReport};

/// A device by name: `cpu` (burn's flex backend, always there), `cuda` (cargo feature `cuda`),
/// `tch` / `tch-cuda` (cargo feature `tch`, libtorch on the CPU or the first GPU).
// burn 0.22 marks its libtorch backend deprecated; it stays because it builds offline given a
// libtorch, where `cuda` needs cubecl's LLVM download at build time (docs/known-issues.md).
#[allow(deprecated)]
pub fn device_named(name: &str, autodiff: bool) -> Result<burn::tensor::Device, DepthError> {
    let device = match name {
        "cpu" | "flex" => burn::tensor::Device::flex(),
        #[cfg(feature = "cuda")]
        "cuda" => burn::tensor::Device::cuda(0),
        #[cfg(not(feature = "cuda"))]
        "cuda" => {
            return Err(DepthError::Options(
                "this build has no CUDA backend: build with --features cuda".into(),
            ))
        }
        #[cfg(feature = "tch")]
        "tch" => burn::tensor::Device::libtorch(),
        #[cfg(feature = "tch")]
        "tch-cuda" => {
            // libtorch would abort deep in the first tensor op; say it up front.
            if !tch::Cuda::is_available() {
                return Err(DepthError::Options(
                    "tch-cuda: libtorch finds no CUDA device (no NVIDIA GPU or driver here); use --device tch or cpu"
                        .into(),
                ));
            }
            burn::tensor::Device::libtorch_cuda(0)
        }
        #[cfg(not(feature = "tch"))]
        "tch" | "tch-cuda" => {
            return Err(DepthError::Options(
                "this build has no libtorch backend: build with --features tch".into(),
            ))
        }
        other => {
            return Err(DepthError::Options(format!(
                "unknown device {other:?} (cpu, cuda, tch, tch-cuda)"
            )))
        }
    };
    Ok(if autodiff { device.autodiff() } else { device })
}

/// The device a run uses: burn's `flex` CPU backend by default.
pub fn cpu_device(autodiff: bool) -> burn::tensor::Device {
    let d = burn::tensor::Device::flex();
    if autodiff {
        d.autodiff()
    } else {
        d
    }
}
