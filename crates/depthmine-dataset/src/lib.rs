//! # depthmine-dataset
//!
//! The on-disk pieces of a depthmine dataset that its writer (the miner) and its readers (the
//! depth network, merge, view) share, with no dependency on either side:
//!
//! - `npy`: NumPy `.npy` float32 arrays (the YouTube3D annotation format), with every size
//!   in the header checked against the bytes present before anything is allocated;
//! - [`safe_path`]: the one check that a path read from a dataset file (manifest, `index.csv`,
//!   `records.jsonl`) is relative, has no `..` and stays inside its root, and that a video id
//!   is a plain file name;
//! - `atomic`: write to a temporary name unique per host and process, fsync, rename, fsync
//!   the folder; clean the temporaries a killed run left;
//! - `lock`: an exclusive lock on an output folder, so two writers never share one;
//! - `hash`: SHA-256 and a stable string salt; [`seed`]: the one seed derivation;
//! - `record`: the JSON record of one two-view reconstruction (what QANet scores);
//! - `layout`, [`manifest`], `run_info`, `index`, `merge`: the YouTube3D-format folder
//!   the miner writes — where each file goes, the per-video manifests, `run.json`, the global
//!   `index.csv`/`records.jsonl` rebuilt from the manifests, and merging shard folders;
//! - `best_epoch`: which epoch a trainer on such data keeps (QANet's and the depth net's).

#![warn(missing_docs)]

mod error;

mod atomic;
mod best_epoch;
mod hash;
mod index;
mod layout;
mod lock;
pub mod manifest;
mod merge;
mod npy;
mod record;
mod rejection;
mod run_info;
pub mod safe_path;
pub mod seed;

pub use atomic::{clean_temporaries, sync_dir, temporary_path, write_atomically};
pub use best_epoch::{BestEpoch, Goal};
pub use error::{DatasetError, ParseError};
pub use hash::{salt, sha256_hex};
pub use index::{index_lines, rebuild_index, DatasetSummary, IndexLine, IndexLineError, IndexLineProblem};
pub use layout::{BadManifest, Layout, ManifestScan};
pub use lock::FolderLock;
pub use merge::{merge_datasets, MergeOutcome};
pub use npy::{parse_npy_f32, read_npy_f32, write_npy_f32, NpyArray, NpyError};
pub use record::{
    parse_records_jsonl, GtQualityRecord, PointRecord, ReconstructionRecord, RecordsLineError, TimingsRecord,
    TwoViewTimings,
};
pub use rejection::PairRejection;
pub use run_info::RunInfo;
pub use safe_path::{check_file_name, check_relative, join_inside};
