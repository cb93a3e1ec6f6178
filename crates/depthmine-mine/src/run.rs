//! A mining run over many inputs: shard selection, resume (skip videos with a manifest), the
//! parallel loop, the rebuilt index and the report.

use std::path::{Path, PathBuf};

use depthmine_geometry::ReconstructionRecord;
use depthmine_qanet::{Device, LoadedModel};
use rayon::prelude::*;

use crate::dataset::{rebuild_index, DatasetSummary, Layout, RunInfo};
use crate::error::MineError;
use crate::external::Reconstructor;
use crate::manifest::{VideoManifest, VideoStatus};
use crate::options::MineOptions;
use crate::report::write_report;
use crate::video_job::mine_video;
use depthmine_dataset::{sha256_hex, write_atomically};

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
    /// Inputs given twice under different names (same canonical path): mined once.
    pub duplicates: Vec<String>,
    /// Manifests that could not be read or trusted: their videos were mined again.
    pub redone: Vec<String>,
    /// Temporary files of killed writers removed at the start.
    pub temporaries_removed: usize,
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

/// Whether `out` may be resumed with `info`: a folder with manifests but no `run.json`, or one
/// written by another depthmine version, is refused unless `force_resume` (then `run.json` is
/// rewritten); other options or another model are always refused.
fn check_resume(layout: &Layout, info: &RunInfo, force_resume: bool) -> Result<(), MineError> {
    match RunInfo::read(layout)? {
        Some(existing) => {
            existing.check_same(info, &layout.run_info(), force_resume)?;
            if existing.depthmine_version != info.depthmine_version {
                info.write(layout)?;
            }
            Ok(())
        }
        None => {
            let has_manifests = std::fs::read_dir(layout.manifests_dir())
                .map(|mut d| d.next().is_some())
                .unwrap_or(false);
            if has_manifests && !force_resume {
                return Err(MineError::OptionsChanged {
                    path: layout.run_info(),
                    message: "missing, but the folder holds manifests of an earlier run, so its options are unknown; --force-resume continues it with this run's".into(),
                });
            }
            info.write(layout)
        }
    }
}

/// The inputs with one entry per video id (the first name given wins) and the dropped names.
fn distinct_videos(inputs: &[PathBuf]) -> (Vec<(String, &PathBuf)>, Vec<String>) {
    let mut seen = std::collections::HashSet::new();
    let mut kept = Vec::new();
    let mut dropped = Vec::new();
    for p in inputs {
        let id = Layout::video_id(p);
        if seen.insert(id.clone()) {
            kept.push((id, p));
        } else {
            dropped.push(p.to_string_lossy().into_owned());
        }
    }
    (kept, dropped)
}

/// Mines `inputs` into `out` on the current rayon pool (several videos at once, and the frames
/// and pairs of each in parallel). Videos with a usable manifest in `out` are skipped; see
/// [`check_resume`] for when an existing folder is refused. Holds `out`'s lock throughout, so
/// a second writer fails at once ([`depthmine_dataset::DatasetError::Locked`]).
pub fn mine(
    inputs: &[PathBuf],
    out: &Path,
    options: &MineOptions,
    scorer: &Scorer,
    reconstructor: &Reconstructor,
    force_resume: bool,
    on_event: &(dyn Fn(MineEvent) + Sync),
) -> Result<MineSummary, MineError> {
    options.validate().map_err(MineError::Options)?;
    let layout = Layout::new(out);
    let _lock = depthmine_dataset::FolderLock::acquire(out, "mine")?;
    let temporaries_removed = depthmine_dataset::clean_temporaries(out)?;
    let info = run_info(options, scorer, reconstructor);
    check_resume(&layout, &info, force_resume)?;
    let (videos, duplicates) = distinct_videos(inputs);
    reconstructor.check_inputs(videos.iter().map(|(_, p)| p.as_path()))?;
    let mut redone = Vec::new();
    let todo: Vec<&PathBuf> = videos
        .iter()
        .filter(|(id, _)| match layout.manifest_state(id) {
            None => true,
            Some(Ok(_)) => false,
            Some(Err(bad)) => {
                redone.push(bad.to_string());
                true
            }
        })
        .map(|(_, p)| *p)
        .collect();
    on_event(MineEvent::Started {
        inputs: videos.len(),
        already_done: videos.len() - todo.len(),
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
        skipped_done: videos.len() - todo.len(),
        duplicates,
        redone,
        temporaries_removed,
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
