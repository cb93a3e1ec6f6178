//! A mining run over many inputs: resume (skip videos with a manifest), the parallel loop and
//! the rebuilt index. The HTML report is the caller's (the CLI writes it after the run).

use std::path::{Path, PathBuf};

use depthmine_dataset::manifest::{VideoManifest, VideoStatus};
use depthmine_dataset::{rebuild_index, sha256_hex, write_atomically, DatasetError, DatasetSummary, Layout, RunInfo};
use rayon::prelude::*;

use crate::error::MineError;
use crate::miner::Miner;

/// Progress of a run (the library never prints; the CLI draws bars from these).
#[derive(Debug)]
pub enum MineEvent<'a> {
    /// How many inputs this run will look at, and how many are already done.
    Started {
        /// Distinct inputs of this run.
        inputs: usize,
        /// Of them, already mined by an earlier run.
        already_done: usize,
    },
    /// A video is starting.
    VideoStarted {
        /// The input.
        input: &'a Path,
    },
    /// A pair was processed; `kept` when its reconstruction passed the filter.
    PairDone {
        /// Whether it was kept.
        kept: bool,
    },
    /// A video is done (its manifest is written).
    VideoFinished {
        /// Its manifest.
        manifest: &'a VideoManifest,
    },
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct MineSummary {
    /// Inputs mined in this run.
    pub processed: usize,
    /// Inputs skipped because an earlier run mined them.
    pub skipped_done: usize,
    /// Inputs given twice under different names (same canonical path): mined once.
    pub duplicates: Vec<String>,
    /// Manifests that could not be read or trusted: their videos were mined again.
    pub redone: Vec<String>,
    /// Temporary files of killed writers removed at the start.
    pub temporaries_removed: usize,
    /// (input, reason) of every input that failed in this run.
    pub failed: Vec<(String, String)>,
    /// Images written in this run.
    pub images: usize,
    /// Relative-depth pairs written in this run.
    pub point_pairs: usize,
    /// The folder's manifests after the run, sorted by video id (for the report).
    pub manifests: Vec<VideoManifest>,
    /// The whole folder after the run (earlier runs and other shards included).
    pub dataset: DatasetSummary,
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

impl Miner<'_> {
    /// The `run.json` of this miner's options, model and reconstructor.
    pub fn run_info(&self) -> RunInfo {
        let text = format!(
            "{:?} reconstructions: {}",
            self.options,
            self.reconstructor.fingerprint()
        );
        RunInfo {
            depthmine_version: env!("CARGO_PKG_VERSION").to_string(),
            options_sha256: sha256_hex(text.as_bytes()),
            options: text,
            model_sha256: self.scorer.model_sha256().to_string(),
            threshold: self.options.threshold,
        }
    }

    /// Whether the folder may be resumed: one with manifests but no `run.json`, or one written
    /// by another depthmine version, is refused unless `force_resume` (then `run.json` is
    /// rewritten); other options or another model are always refused.
    fn check_resume(&self, force_resume: bool) -> Result<(), MineError> {
        let (layout, info) = (&self.layout, self.run_info());
        match RunInfo::read(layout)? {
            Some(existing) => {
                existing.check_same(&info, &layout.run_info(), force_resume)?;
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
                    return Err(DatasetError::OptionsChanged {
                        path: layout.run_info(),
                        message: "missing, but the folder holds manifests of an earlier run, so its options are unknown; --force-resume continues it with this run's".into(),
                    }
                    .into());
                }
                Ok(info.write(layout)?)
            }
        }
    }

    /// Mines `inputs` on the current rayon pool (several videos at once, and the frames and
    /// pairs of each in parallel). Videos with a usable manifest in the folder are skipped; see
    /// `check_resume` for when an existing folder is refused. Holds the folder's lock
    /// throughout, so a second writer fails at once ([`DatasetError::Locked`]).
    pub fn run(
        &self,
        inputs: &[PathBuf],
        force_resume: bool,
        on_event: &(dyn Fn(MineEvent) + Sync),
    ) -> Result<MineSummary, MineError> {
        self.options.validate()?;
        let layout = &self.layout;
        let _lock = depthmine_dataset::FolderLock::acquire(&layout.root, "mine")?;
        let temporaries_removed = depthmine_dataset::clean_temporaries(&layout.root)?;
        self.check_resume(force_resume)?;
        let (videos, duplicates) = distinct_videos(inputs);
        self.reconstructor
            .check_inputs(videos.iter().map(|(_, p)| p.as_path()))?;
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
                let manifest = self.mine_video(input, &on_pair)?;
                let path = layout.manifest(&manifest.video_id);
                let text =
                    serde_json::to_string_pretty(&manifest).map_err(|e| DatasetError::format(&path, e.to_string()))?;
                // Last: the manifest marks the video as done.
                write_atomically(&path, text.as_bytes())?;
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
        (summary.manifests, summary.dataset) = rebuild_index(layout)?;
        Ok(summary)
    }
}
