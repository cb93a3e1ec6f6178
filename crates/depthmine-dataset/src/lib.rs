//! # depthmine-dataset
//!
//! The on-disk pieces of a depthmine dataset that its writer (the miner) and its readers (the
//! depth network, merge, view) share, with no dependency on either side:
//!
//! - [`npy`]: NumPy `.npy` float32 arrays (the YouTube3D annotation format), with every size
//!   in the header checked against the bytes present before anything is allocated;
//! - [`safe_path`]: the one check that a path read from a dataset file (manifest, `index.csv`,
//!   `records.jsonl`) is relative, has no `..` and stays inside its root, and that a video id
//!   is a plain file name;
//! - [`atomic`]: write to a temporary name unique per host and process, fsync, rename, fsync
//!   the folder; clean the temporaries a killed run left;
//! - [`lock`]: an exclusive lock on an output folder, so two writers never share one;
//! - [`hash`]: SHA-256 and the one seed-derivation helper.

mod error;

pub mod atomic;
pub mod hash;
pub mod lock;
pub mod manifest;
pub mod npy;
pub mod safe_path;

pub use atomic::{clean_temporaries, sync_dir, write_atomically};
pub use error::DatasetError;
pub use hash::{salt, sha256_hex};
pub use lock::FolderLock;
pub use npy::{parse_npy_f32, read_npy_f32, write_npy_f32, NpyArray};
pub use safe_path::{check_file_name, check_relative, join_inside};
