//! # depthmine-export
//!
//! depthmine's outputs in the formats other tools of the field read, so that a user can look at
//! a reconstruction in COLMAP or a point-cloud viewer and train on a mined dataset with the
//! loaders they already have:
//!
//! - [`ColmapModel`]: a two-view reconstruction as a COLMAP text model (`cameras.txt` with the
//!   estimated focal length, `images.txt`, `points3D.txt` with colours and reprojection errors);
//! - [`ply_bytes`]: its points as a coloured binary PLY;
//! - [`export_webdataset`]: a mined dataset as WebDataset tar shards (`<key>.jpg`, `<key>.npy`,
//!   `<key>.json`), byte-identical for the same dataset;
//! - [`export_youtube3d_pkl`] and [`numpy_pickle_f32`]: the YouTube3D release's own annotation
//!   format, a 5×N NumPy array pickled with protocol 2 (what its loader's `pickle.load` reads,
//!   in Python 2.7 and 3).
//!
//! Every file is written under a temporary name and renamed, so an interrupted export never
//! leaves a half-written shard or model.

#![warn(missing_docs)]

mod colmap;
mod dataset_entries;
mod error;
mod pickle;
mod ply;
mod webdataset;
mod youtube3d_pkl;

pub use colmap::{ColmapImage, ColmapModel, ColmapPoint, Colours, SimplePinhole};
pub use dataset_entries::{read_dataset_entries, DatasetEntry};
pub use error::ExportError;
pub use pickle::numpy_pickle_f32;
pub use ply::ply_bytes;
pub use webdataset::{export_webdataset, WebDatasetOptions, WebDatasetSummary};
pub use youtube3d_pkl::{export_youtube3d_pkl, Youtube3dPklSummary};
