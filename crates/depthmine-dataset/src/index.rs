//! The global index of a dataset folder (`index.csv`, `records.jsonl`, `failures.jsonl`),
//! rebuilt from the per-video manifests after every run and merge; and the one reader of an
//! `index.csv`'s lines, for everything that reads a dataset back.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::atomic::write_atomically;
use crate::error::DatasetError;
use crate::layout::{Layout, ManifestScan};
use crate::manifest::{VideoManifest, VideoStatus};
use crate::safe_path::{join_inside, UnsafePath};

/// One line of an `index.csv`: the two paths as written (trimmed) and joined to the index's
/// folder, both checked to stay inside it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IndexLine {
    /// 1-based line number in the file.
    pub line: usize,
    /// The image path as written.
    pub image_rel: String,
    /// The annotation path as written.
    pub annotation_rel: String,
    /// `image_rel` inside the folder.
    pub image: PathBuf,
    /// `annotation_rel` inside the folder.
    pub annotation: PathBuf,
}

/// Why a line of an `index.csv` was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IndexLineProblem {
    /// Not `image_path,annotation_path`.
    #[error("expected image_path,annotation_path")]
    Syntax,
    /// A path that would leave the folder.
    #[error(transparent)]
    Unsafe(#[from] UnsafePath),
}

/// A refused line: its 1-based number and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {problem}")]
pub struct IndexLineError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub problem: IndexLineProblem,
}

/// The lines of an `index.csv` whose text is `text` and whose folder is `base`, in order
/// (blank lines and `#` comments skipped), each read or refused. Whether the files exist is the
/// caller's question: an index is data from elsewhere, and this only decides which paths may be
/// followed.
pub fn index_lines<'a>(text: &'a str, base: &'a Path) -> impl Iterator<Item = Result<IndexLine, IndexLineError>> + 'a {
    text.lines().enumerate().filter_map(move |(k, line)| {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            return None;
        }
        let refuse = |problem: IndexLineProblem| IndexLineError { line: k + 1, problem };
        let read = || {
            let (image_rel, annotation_rel) = line
                .split_once(',')
                .map(|(a, b)| (a.trim().to_owned(), b.trim().to_owned()))
                .ok_or_else(|| refuse(IndexLineProblem::Syntax))?;
            let inside = |p: &str| join_inside(base, p).map_err(|e| refuse(e.into()));
            let (image, annotation) = (inside(&image_rel)?, inside(&annotation_rel)?);
            Ok(IndexLine {
                line: k + 1,
                image_rel,
                annotation_rel,
                image,
                annotation,
            })
        };
        Some(read())
    })
}

/// Totals of a dataset folder.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DatasetSummary {
    /// Videos with a manifest.
    pub videos: usize,
    /// Of them, failed.
    pub failed: usize,
    /// Images written.
    pub images: usize,
    /// Relative-depth pairs written.
    pub point_pairs: usize,
    /// Manifests left out of the index (unreadable, or with unsafe paths), each with why.
    pub refused: Vec<String>,
}

/// Rewrites `index.csv`, `records.jsonl` and `failures.jsonl` from the manifests (sorted by
/// video id, then frame: the same files however the work was split or resumed).
pub fn rebuild_index(layout: &Layout) -> Result<(Vec<VideoManifest>, DatasetSummary), DatasetError> {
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
            records.push_str(
                &serde_json::to_string(r).map_err(|e| DatasetError::format(layout.records(), e.to_string()))?,
            );
            records.push('\n');
        }
    }
    write_atomically(&layout.index_csv(), index.as_bytes())?;
    write_atomically(&layout.records(), records.as_bytes())?;
    write_atomically(&layout.failures(), failures.as_bytes())?;
    Ok((manifests, summary))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_lines_are_trimmed_checked_and_numbered_in_order() {
        let base = Path::new("/data/ds");
        let text = "# comment\n\n images/a.jpg , annotations/a.npy \nno-comma\n../x.jpg,a.npy\n";
        let lines: Vec<_> = index_lines(text, base).collect();
        assert_eq!(lines.len(), 3);
        let first = lines[0].as_ref().expect("line 3 reads");
        assert_eq!((first.line, first.image_rel.as_str()), (3, "images/a.jpg"));
        assert_eq!(first.annotation, base.join("annotations/a.npy"));
        assert_eq!(
            lines[1],
            Err(IndexLineError {
                line: 4,
                problem: IndexLineProblem::Syntax
            })
        );
        let e = lines[2].as_ref().expect_err("escapes");
        assert!(e.line == 5 && matches!(e.problem, IndexLineProblem::Unsafe(_)), "{e}");
        assert!(e.to_string().starts_with("line 5: unsafe path"), "{e}");
    }
}
