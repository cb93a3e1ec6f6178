//! # depthmine-mine
//!
//! The product: videos in, a YouTube3D-format relative-depth dataset out (docs/architecture.md §6, §8;
//! the folder format is `depthmine-dataset`'s).
//!
//! ```text
//! input ─► decode once: shots as frames arrive ─► pairs planned causally (seeded) plan
//!       ─► drop pairs the camera barely moved in (sparse flow on previews)        prescreen
//!       ─► hold each grid frame, SIFT it once when a pair needs it                frame_window
//!       ─► matches ─► two-view reconstruction (or an external record)           pair_job
//!       ─► QANet score ─► keep if ≥ τ ─► per frame the best kept reconstruction  scorer, frame_choice
//!       ─► relative-depth pairs ─► images/…jpg + annotations/….npy               relative_depth, image_writer
//!       ─► a per-video manifest                                                 video_job
//! manifests ─► index.csv, records.jsonl, failures.jsonl (rebuilt after every run)  run
//! ```
//!
//! A [`Miner`] holds what a run shares (folder, options, scorer, reconstructor);
//! [`Miner::run`] mines many inputs, [`Miner::mine_video`] one, and [`Miner::mine_source`]
//! one from any [`depthmine_video::FrameSource`].
//!
//! `--reconstructions FILE` replaces the SIFT → two-view steps by records made elsewhere
//! ([`ExternalRecords`]), so another SfM tool's reconstructions of the same pairs go through the same
//! filter and sampler.
//!
//! A video is the unit of work: its manifest is written last (atomically), so a finished video
//! is never redone and a killed run resumes where it stopped; the pass holds only the frames
//! within the largest pair gap, so memory does not grow with the video.

#![warn(missing_docs)]

mod draw;
mod error;
mod external;
mod frame_choice;
mod frame_window;
mod image_writer;
mod jpeg;
mod miner;
mod options;
mod pair_job;
mod plan;
mod prescreen;
mod record_sink;
mod relative_depth;
mod relative_rule;
mod run;
mod scan;
mod scorer;
mod shard;
mod video_job;

pub use draw::{draw_pairs, pairs_svg, BadAnnotation};
pub use error::MineError;
pub use external::{ExternalRecords, InputRecords, Reconstructor};
pub use frame_choice::{BestPerFrame, Candidate};
pub use frame_window::{FrameWindow, HeldFrame};
pub use jpeg::encode_rgb as encode_jpeg_rgb;
pub use miner::Miner;
pub use options::{
    FrameChoice, MineOptions, PairOptions, PrescreenOptions, RankBy, RankScope, RelativeDepthOptions, TopFraction,
};
pub use pair_job::{pair_timings, rejection_of, PairGeometry};
pub use plan::{plan_pairs, FramePair, LaterUse, PairPlanner, PlannedFrame};
pub use prescreen::{screen_pairs, Screened};
pub use relative_depth::{sample_relative_pairs, RelativePair};
pub use run::{MineEvent, MineSummary};
pub use scorer::Scorer;
pub use shard::{select_shard, Shard, ShardError};
pub use video_job::OpenSource;
