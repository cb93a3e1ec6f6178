//! # depthmine-depth
//!
//! Training and evaluating a single-image depth network on relative-depth pairs (paper §4.2,
//! DESIGN.md §9):
//!
//! ```text
//! YouTube3D index.csv + 5×N .npy  ─┐
//! DIW CSV (1-indexed, < / >)      ─┴─► Sample (image + pairs in [0, 1]) ─► augment (zoom, crop,
//!   rotation ±10°, flip; image and points together) ─► hourglass (burn) ─► z per pixel
//!   ─► ranking loss on the pairs ─► Adam;   z ─► WHDR
//! ```

pub mod augment;
pub mod data;
pub mod error;
pub mod loss;
pub mod model;
pub mod model_file;
pub mod train;
pub mod whdr;

pub use augment::{augment_sample, AugmentOptions, PreparedSample};
pub use data::{read_diw_csv, read_youtube3d_index, PointPair, Sample};
pub use error::DepthError;
pub use loss::{ranking_loss, ranking_loss_reference};
pub use model::{Hourglass, HourglassConfig};
pub use model_file::{load_model, save_model, DepthModel};
pub use train::{predict, train, DepthTrainOptions, EpochReport, TrainedDepth};
pub use whdr::{whdr, WhdrReport};

/// The device a run uses: burn's `flex` CPU backend by default.
pub fn cpu_device(autodiff: bool) -> burn::tensor::Device {
    let d = burn::tensor::Device::flex();
    if autodiff {
        d.autodiff()
    } else {
        d
    }
}
