//! Merging dataset folders (the shards of one run) into one.

use std::path::{Path, PathBuf};

use crate::atomic::write_atomically;
use crate::error::DatasetError;
use crate::index::{rebuild_index, DatasetSummary};
use crate::layout::{BadManifest, Layout};
use crate::manifest::VideoManifest;
use crate::run_info::RunInfo;

/// What identifies a video's output in a merge: its images and their annotation hashes.
fn merge_key(m: &VideoManifest) -> Vec<(String, String)> {
    m.images
        .iter()
        .map(|r| (r.image_path.clone(), r.annotation_sha256.clone()))
        .collect()
}

/// Copies `rel` from one dataset folder to another; both ends are checked to stay inside
/// their folders (symbolic links included).
fn copy_file(from: &Layout, to: &Layout, rel: &str) -> Result<(), DatasetError> {
    let unsafe_path = |root: &Path, e: crate::safe_path::UnsafePath| DatasetError::format(root, e.to_string());
    let src = crate::join_inside(&from.root, rel).map_err(|e| unsafe_path(&from.root, e))?;
    let dst = crate::join_inside(&to.root, rel).map_err(|e| unsafe_path(&to.root, e))?;
    let bytes = std::fs::read(&src).map_err(|e| DatasetError::io(&src, e))?;
    write_atomically(&dst, &bytes)
}

/// What a merge did: the merged folder's manifests and totals, and the input manifests it
/// refused (unreadable, or with paths that would leave the folder; nothing of theirs is copied).
#[derive(Debug, Clone, Default)]
pub struct MergeOutcome {
    /// The merged folder's manifests, sorted by video id.
    pub manifests: Vec<VideoManifest>,
    /// The merged folder's totals.
    pub summary: DatasetSummary,
    /// Input manifests that were refused.
    pub refused: Vec<BadManifest>,
}

/// Joins dataset folders (the shards of one run) into `out`: every video's files and manifest
/// are copied, then the index is rebuilt. A video in two inputs must be identical in both.
/// Holds `out`'s lock throughout; a refused manifest is reported and the merge goes on.
pub fn merge_datasets(inputs: &[PathBuf], out: &Path) -> Result<MergeOutcome, DatasetError> {
    let _lock = crate::FolderLock::acquire(out, "merge")?;
    crate::clean_temporaries(out)?;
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
        let info = RunInfo::read(&layout)?
            .ok_or_else(|| DatasetError::format(dir, "not a depthmine dataset folder (no run.json)"))?;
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
                    return Err(DatasetError::MergeConflict {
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
                    // The COLMAP model a `--keep-reconstructions` run wrote beside it, if any.
                    let model = Layout::reconstruction_rel(&m.video_id, r.frame);
                    for file in ["cameras.txt", "images.txt", "points3D.txt"] {
                        let rel = format!("{model}/{file}");
                        if layout.path(&rel).is_file() {
                            copy_file(&layout, &target, &rel)?;
                        }
                    }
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
