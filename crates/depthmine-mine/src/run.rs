//! A mining run over many inputs: shard selection, resume (skip videos with a manifest), the
//! parallel loop, the rebuilt index and the report.

use std::path::{Path, PathBuf};

use depthmine_geometry::ReconstructionRecord;
use depthmine_qanet::{Device, LoadedModel};
use rayon::prelude::*;

use crate::dataset::{rebuild_index, DatasetSummary, Layout, RunInfo};
use crate::error::MineError;
use crate::external::Reconstructor;
use crate::fsutil::{sha256_hex, write_atomically};
use crate::manifest::{VideoManifest, VideoStatus};
use crate::options::MineOptions;
use crate::report::write_report;
use crate::video_job::mine_video;

/// QANet with the device it runs on: scores reconstructions in batches.
pub struct Scorer {
    pub model: LoadedModel,
    pub device: Device,
    pub model_sha256: String,
}

impl Scorer {
    pub fn new(model: LoadedModel, device: Device) -> Self {
        let model_sha256 = model.sha256.clone();
        Self {
            model,
            device,
            model_sha256,
        }
    }

    pub fn score(&self, records: &[ReconstructionRecord]) -> Vec<f64> {
        self.model.score_records(records)
    }
}

/// Worker `index` of `count` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N`.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| format!("shard {text:?} is not I/N"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("shard index {i:?} is not a number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("shard count {n:?} is not a number"))?;
        Shard::new(index, count)
    }

    pub fn new(index: usize, count: usize) -> Result<Shard, String> {
        if count == 0 || index >= count {
            return Err(format!("shard {index}/{count}: need 0 ≤ index < count"));
        }
        Ok(Shard { index, count })
    }
}

/// The inputs of one shard: every `count`-th input starting at `index`, in input order.
pub fn select_shard(inputs: &[PathBuf], shard: Shard) -> Vec<PathBuf> {
    inputs
        .iter()
        .enumerate()
        .filter(|(k, _)| k % shard.count == shard.index)
        .map(|(_, p)| p.clone())
        .collect()
}

/// Progress of a run (the library never prints; the CLI draws bars from these).
#[derive(Debug)]
pub enum MineEvent<'a> {
    /// How many inputs this run will look at, and how many are already done.
    Started {
        inputs: usize,
        already_done: usize,
    },
    VideoStarted {
        input: &'a Path,
    },
    /// A pair was processed; `kept` when its reconstruction passed the filter.
    PairDone {
        kept: bool,
    },
    VideoFinished {
        manifest: &'a VideoManifest,
    },
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct MineSummary {
    pub processed: usize,
    pub skipped_done: usize,
    /// (input, reason) of every input that failed in this run.
    pub failed: Vec<(String, String)>,
    pub images: usize,
    pub point_pairs: usize,
    /// The whole folder after the run (earlier runs and other shards included).
    pub dataset: DatasetSummary,
}

fn run_info(options: &MineOptions, scorer: &Scorer, reconstructor: &Reconstructor) -> RunInfo {
    let text = format!("{options:?} reconstructions: {}", reconstructor.fingerprint());
    RunInfo {
        depthmine_version: env!("CARGO_PKG_VERSION").to_string(),
        options_sha256: sha256_hex(text.as_bytes()),
        options: text,
        model_sha256: scorer.model_sha256.clone(),
        threshold: options.threshold,
    }
}

/// Mines `inputs` into `out` on the current rayon pool (several videos at once, and the frames
/// and pairs of each in parallel). Videos with a manifest in `out` are skipped.
pub fn mine(
    inputs: &[PathBuf],
    out: &Path,
    options: &MineOptions,
    scorer: &Scorer,
    reconstructor: &Reconstructor,
    on_event: &(dyn Fn(MineEvent) + Sync),
) -> Result<MineSummary, MineError> {
    options.validate().map_err(MineError::Options)?;
    let layout = Layout::new(out);
    std::fs::create_dir_all(out).map_err(|e| MineError::io(out, e))?;
    let info = run_info(options, scorer, reconstructor);
    match RunInfo::read(&layout)? {
        Some(existing) => existing.check_same(&info, &layout.run_info())?,
        None => info.write(&layout)?,
    }
    let todo: Vec<&PathBuf> = inputs
        .iter()
        .filter(|p| !layout.manifest(&Layout::video_id(p)).is_file())
        .collect();
    on_event(MineEvent::Started {
        inputs: inputs.len(),
        already_done: inputs.len() - todo.len(),
    });
    let on_pair = |kept: bool| on_event(MineEvent::PairDone { kept });
    let results: Vec<Result<VideoManifest, MineError>> = todo
        .par_iter()
        .map(|input| {
            on_event(MineEvent::VideoStarted { input });
            let manifest = mine_video(input, &layout, options, scorer, reconstructor, &on_pair)?;
            let text = serde_json::to_string_pretty(&manifest).map_err(|e| MineError::Options(e.to_string()))?;
            // Last: the manifest marks the video as done.
            write_atomically(&layout.manifest(&manifest.video_id), text.as_bytes())?;
            on_event(MineEvent::VideoFinished { manifest: &manifest });
            Ok(manifest)
        })
        .collect();
    let mut summary = MineSummary {
        skipped_done: inputs.len() - todo.len(),
        ..Default::default()
    };
    for r in results {
        let m = r?;
        summary.processed += 1;
        summary.images += m.stats.images;
        summary.point_pairs += m.stats.point_pairs;
        if m.status == VideoStatus::Failed {
            summary
                .failed
                .push((m.input.clone(), m.reason.clone().unwrap_or_default()));
        }
    }
    let (manifests, dataset) = rebuild_index(&layout)?;
    write_report(&layout, &manifests, options.threshold)?;
    summary.dataset = dataset;
    Ok(summary)
}
