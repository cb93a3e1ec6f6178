//! The dataset folder (DESIGN.md §8): where each file goes, the global index rebuilt from the
//! per-video manifests, and merging shard folders.
//!
//! ```text
//! DIR/images/<video_id>/<frame>.jpg        DIR/index.csv      image_path,annotation_path (no header)
//! DIR/annotations/<video_id>/<frame>.npy   DIR/records.jsonl  one ImageRecord per image
//! DIR/manifests/<video_id>.json            DIR/failures.jsonl {"input", "reason"} per failed input
//! DIR/run.json                             DIR/report.html
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::MineError;
use crate::manifest::{VideoManifest, VideoStatus};
use depthmine_dataset::{sha256_hex, write_atomically};

/// Paths inside a dataset folder.
#[derive(Debug, Clone)]
pub struct Layout {
    pub root: PathBuf,
}

impl Layout {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// A folder-safe, unique name for an input: its file stem and 8 hex digits of the hash of
    /// its canonical path (two `clip.mp4` in different folders never collide; `clips/a.mp4`,
    /// `./clips/a.mp4` and `/data/clips/a.mp4` are one video). A path that does not exist
    /// (it will fail) is made absolute without resolving links.
    pub fn video_id(input: &Path) -> String {
        let stem: String = input
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .take(48)
            .collect();
        let canonical = std::fs::canonicalize(input).unwrap_or_else(|_| {
            let absolute = std::path::absolute(input).unwrap_or_else(|_| input.to_path_buf());
            absolute
                .components()
                .filter(|c| !matches!(c, std::path::Component::CurDir))
                .collect()
        });
        let hash = sha256_hex(canonical.to_string_lossy().as_bytes());
        format!("{}-{}", if stem.is_empty() { "input" } else { &stem }, &hash[..8])
    }

    pub fn image_rel(video_id: &str, frame: usize) -> String {
        format!("images/{video_id}/{frame:06}.jpg")
    }

    pub fn annotation_rel(video_id: &str, frame: usize) -> String {
        format!("annotations/{video_id}/{frame:06}.npy")
    }

    pub fn path(&self, rel: &str) -> PathBuf {
        self.root.join(rel)
    }

    pub fn manifests_dir(&self) -> PathBuf {
        self.root.join("manifests")
    }

    pub fn manifest(&self, video_id: &str) -> PathBuf {
        self.manifests_dir().join(format!("{video_id}.json"))
    }

    pub fn run_info(&self) -> PathBuf {
        self.root.join("run.json")
    }

    pub fn index_csv(&self) -> PathBuf {
        self.root.join("index.csv")
    }

    pub fn records(&self) -> PathBuf {
        self.root.join("records.jsonl")
    }

    pub fn failures(&self) -> PathBuf {
        self.root.join("failures.jsonl")
    }

    pub fn report(&self) -> PathBuf {
        self.root.join("report.html")
    }

    /// Removes what a killed run may have left of one video's images and annotations.
    pub fn clear_video(&self, video_id: &str) -> Result<(), MineError> {
        for dir in [
            self.root.join("images").join(video_id),
            self.root.join("annotations").join(video_id),
        ] {
            if dir.exists() {
                std::fs::remove_dir_all(&dir).map_err(|e| MineError::io(&dir, e))?;
            }
        }
        Ok(())
    }

    /// Reads and checks one manifest file: parsed, named after its video id, and every path
    /// in it safe ([`VideoManifest::check_paths`]).
    pub fn read_manifest_file(path: &Path) -> Result<VideoManifest, BadManifest> {
        let bad = |message: String| BadManifest {
            path: path.into(),
            message,
        };
        let bytes = std::fs::read(path).map_err(|e| bad(e.to_string()))?;
        let m = depthmine_dataset::manifest::parse_manifest(&bytes).map_err(bad)?;
        if path.file_stem().is_none_or(|s| s.to_string_lossy() != m.video_id) {
            return Err(bad(format!(
                "names video {:?}, but the file is not {}.json",
                m.video_id, m.video_id
            )));
        }
        Ok(m)
    }

    /// Whether `video_id` has a usable manifest (done), a bad one (to be redone), or none.
    pub fn manifest_state(&self, video_id: &str) -> Option<Result<VideoManifest, BadManifest>> {
        let path = self.manifest(video_id);
        path.is_file().then(|| Self::read_manifest_file(&path))
    }

    /// Every manifest, sorted by video id; those that cannot be read or trusted are set apart
    /// (reported, not fatal: one bad file must not stop every later run).
    pub fn read_manifests(&self) -> Result<ManifestScan, MineError> {
        let dir = self.manifests_dir();
        let mut scan = ManifestScan::default();
        if !dir.is_dir() {
            return Ok(scan);
        }
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(|e| MineError::io(&dir, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "json"))
            .collect();
        paths.sort();
        for p in &paths {
            match Self::read_manifest_file(p) {
                Ok(m) => scan.manifests.push(m),
                Err(b) => scan.bad.push(b),
            }
        }
        Ok(scan)
    }
}

/// A manifest that was refused, and why (an unreadable file, or a path that would leave the
/// dataset folder).
#[derive(Debug, Clone, PartialEq)]
pub struct BadManifest {
    pub path: PathBuf,
    pub message: String,
}

impl std::fmt::Display for BadManifest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.message)
    }
}

/// The manifests of a folder: the usable ones, sorted by video id, and the refused ones.
#[derive(Debug, Clone, Default)]
pub struct ManifestScan {
    pub manifests: Vec<VideoManifest>,
    pub bad: Vec<BadManifest>,
}

/// The options, model and version a dataset folder was mined with (`run.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub depthmine_version: String,
    /// SHA-256 of `options` (the miner's options as text).
    pub options_sha256: String,
    pub options: String,
    pub model_sha256: String,
    pub threshold: Option<f64>,
}

impl RunInfo {
    pub fn read(layout: &Layout) -> Result<Option<RunInfo>, MineError> {
        let path = layout.run_info();
        if !path.is_file() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|e| MineError::io(&path, e))?;
        serde_json::from_str(&text).map(Some).map_err(|e| MineError::Format {
            path,
            message: e.to_string(),
        })
    }

    pub fn write(&self, layout: &Layout) -> Result<(), MineError> {
        let text = serde_json::to_string_pretty(self).map_err(|e| MineError::Options(e.to_string()))?;
        Ok(write_atomically(&layout.run_info(), text.as_bytes())?)
    }

    /// Errors when `other` was mined differently (resuming or merging would mix datasets):
    /// other options, another model, or (unless `allow_version_change`) another depthmine.
    pub fn check_same(&self, other: &RunInfo, path: &Path, allow_version_change: bool) -> Result<(), MineError> {
        let differ = |what: &str| MineError::OptionsChanged {
            path: path.into(),
            message: what.into(),
        };
        if self.depthmine_version != other.depthmine_version && !allow_version_change {
            return Err(differ(&format!(
                "written by depthmine {}, this is {} (`mine --force-resume` continues such a folder)",
                self.depthmine_version, other.depthmine_version
            )));
        }
        if self.options_sha256 != other.options_sha256 {
            return Err(differ("options differ"));
        }
        if self.model_sha256 != other.model_sha256 {
            return Err(differ("QANet model differs"));
        }
        Ok(())
    }
}

/// Totals of a dataset folder.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DatasetSummary {
    pub videos: usize,
    pub failed: usize,
    pub images: usize,
    pub point_pairs: usize,
    /// Manifests left out of the index (unreadable, or with unsafe paths), each with why.
    pub refused: Vec<String>,
}

/// Rewrites `index.csv`, `records.jsonl` and `failures.jsonl` from the manifests (sorted by
/// video id, then frame: the same files however the work was split or resumed).
pub fn rebuild_index(layout: &Layout) -> Result<(Vec<VideoManifest>, DatasetSummary), MineError> {
    let ManifestScan { manifests, bad } = layout.read_manifests()?;
    let mut index = String::new();
    let mut records = String::new();
    let mut failures = String::new();
    let mut summary = DatasetSummary {
        refused: bad.iter().map(|b| b.to_string()).collect(),
        ..Default::default()
    };
    for m in &manifests {
        summary.videos += 1;
        if m.status == VideoStatus::Failed {
            summary.failed += 1;
            let line = serde_json::json!({ "input": m.input, "video_id": m.video_id, "reason": m.reason });
            failures.push_str(&line.to_string());
            failures.push('\n');
        }
        let mut images = m.images.clone();
        images.sort_by_key(|r| r.frame);
        for r in &images {
            summary.images += 1;
            summary.point_pairs += r.num_pairs;
            index.push_str(&format!("{},{}\n", r.image_path, r.annotation_path));
            records.push_str(&serde_json::to_string(r).map_err(|e| MineError::Options(e.to_string()))?);
            records.push('\n');
        }
    }
    write_atomically(&layout.index_csv(), index.as_bytes())?;
    write_atomically(&layout.records(), records.as_bytes())?;
    write_atomically(&layout.failures(), failures.as_bytes())?;
    Ok((manifests, summary))
}

/// What identifies a video's output in a merge: its images and their annotation hashes.
fn merge_key(m: &VideoManifest) -> Vec<(String, String)> {
    m.images
        .iter()
        .map(|r| (r.image_path.clone(), r.annotation_sha256.clone()))
        .collect()
}

/// Copies `rel` from one dataset folder to another; both ends are checked to stay inside
/// their folders (symbolic links included).
fn copy_file(from: &Layout, to: &Layout, rel: &str) -> Result<(), MineError> {
    let unsafe_path = |root: &Path, e: depthmine_dataset::safe_path::UnsafePath| MineError::Format {
        path: root.into(),
        message: e.to_string(),
    };
    let src = depthmine_dataset::join_inside(&from.root, rel).map_err(|e| unsafe_path(&from.root, e))?;
    let dst = depthmine_dataset::join_inside(&to.root, rel).map_err(|e| unsafe_path(&to.root, e))?;
    let bytes = std::fs::read(&src).map_err(|e| MineError::io(&src, e))?;
    Ok(write_atomically(&dst, &bytes)?)
}

/// What a merge did: the merged folder's manifests and totals, and the input manifests it
/// refused (unreadable, or with paths that would leave the folder; nothing of theirs is copied).
#[derive(Debug, Clone, Default)]
pub struct MergeOutcome {
    pub manifests: Vec<VideoManifest>,
    pub summary: DatasetSummary,
    pub refused: Vec<BadManifest>,
}

/// Joins dataset folders (the shards of one run) into `out`: every video's files and manifest
/// are copied, then the index is rebuilt. A video in two inputs must be identical in both.
/// Holds `out`'s lock throughout; a refused manifest is reported and the merge goes on.
pub fn merge_datasets(inputs: &[PathBuf], out: &Path) -> Result<MergeOutcome, MineError> {
    let _lock = depthmine_dataset::FolderLock::acquire(out, "merge")?;
    depthmine_dataset::clean_temporaries(out)?;
    let target = Layout::new(out);
    let mut run: Option<(RunInfo, PathBuf)> = RunInfo::read(&target)?.map(|r| (r, target.run_info()));
    let mut seen: std::collections::BTreeMap<String, (PathBuf, Vec<(String, String)>)> = Default::default();
    let mut refused = Vec::new();
    for m in target.read_manifests()?.manifests {
        let key = merge_key(&m);
        seen.insert(m.video_id.clone(), (target.manifest(&m.video_id), key));
    }
    for dir in inputs {
        let layout = Layout::new(dir);
        let info = RunInfo::read(&layout)?.ok_or_else(|| MineError::Format {
            path: dir.clone(),
            message: "not a depthmine dataset folder (no run.json)".into(),
        })?;
        match &run {
            Some((first, _)) => first.check_same(&info, dir, false)?,
            None => {
                info.write(&target)?;
                run = Some((info.clone(), dir.clone()));
            }
        }
        let scan = layout.read_manifests()?;
        refused.extend(scan.bad);
        for m in scan.manifests {
            let key = merge_key(&m);
            if let Some((first, k)) = seen.get(&m.video_id) {
                if *k != key {
                    return Err(MineError::MergeConflict {
                        video_id: m.video_id.clone(),
                        first: first.clone(),
                        second: layout.manifest(&m.video_id),
                    });
                }
                continue;
            }
            if layout.root != target.root {
                for r in &m.images {
                    copy_file(&layout, &target, &r.image_path)?;
                    copy_file(&layout, &target, &r.annotation_path)?;
                }
                copy_file(&layout, &target, &format!("manifests/{}.json", m.video_id))?;
            }
            seen.insert(m.video_id.clone(), (layout.manifest(&m.video_id), key));
        }
    }
    let (manifests, summary) = rebuild_index(&target)?;
    Ok(MergeOutcome {
        manifests,
        summary,
        refused,
    })
}
