//! # depthmine-mine
//!
//! The product: videos in, a YouTube3D-format relative-depth dataset out (DESIGN.md §8, §10).
//!
//! ```text
//! input ─► pass 1: decode, shots ─► plan frame pairs per shot (seeded)
//!       ─► pass 2: decode again, SIFT once per planned frame ─► matches ─► two-view reconstruction
//!       ─► QANet score ─► keep if ≥ τ ─► per frame the best kept reconstruction
//!       ─► relative-depth pairs ─► images/…jpg + annotations/….npy + a per-video manifest
//! manifests ─► index.csv, records.jsonl, failures.jsonl, report.html (rebuilt after every run/merge)
//! ```
//!
//! `--reconstructions FILE` replaces the SIFT → two-view steps by records made elsewhere
//! ([`external`]), so another SfM tool's reconstructions of the same pairs go through the same
//! filter and sampler.
//!
//! A video is the unit of work: its manifest is written last (atomically), so a finished video
//! is never redone and a killed run resumes where it stopped; pass 2 holds only the frames
//! within the largest pair gap, so memory does not grow with the video.

pub mod dataset;
pub mod draw;
pub mod error;
pub mod external;
pub mod manifest;
pub mod options;
pub mod plan;
pub mod relative_depth;
pub mod report;
pub mod run;
pub mod video_job;

pub use dataset::{
    merge_datasets, rebuild_index, BadManifest, DatasetSummary, Layout, ManifestScan, MergeOutcome, RunInfo,
};
pub use depthmine_dataset::{read_npy_f32, write_npy_f32, NpyArray};
pub use draw::draw_pairs;
pub use error::MineError;
pub use external::{ExternalRecords, Reconstructor};
pub use manifest::{ImageRecord, VideoManifest, VideoStats, VideoStatus};
pub use options::{FrameChoice, MineOptions, PairOptions, RelativeDepthOptions};
pub use plan::{plan_pairs, FramePair};
pub use relative_depth::{sample_relative_pairs, RelativePair};
pub use run::{mine, select_shard, MineEvent, MineSummary, Scorer, Shard};
pub use video_job::mine_video;
