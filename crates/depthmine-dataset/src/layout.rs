//! The dataset folder (docs/architecture.md §6, `docs/architecture.md`): where each file goes, and the
//! per-video manifests read back and checked.
//!
//! ```text
//! DIR/images/<video_id>/<frame>.jpg        DIR/index.csv      image_path,annotation_path (no header)
//! DIR/annotations/<video_id>/<frame>.npy   DIR/records.jsonl  one ImageRecord per image
//! DIR/manifests/<video_id>.json            DIR/failures.jsonl {"input", "reason"} per failed input
//! DIR/run.json                             DIR/report.html
//! ```

use std::path::{Path, PathBuf};

use crate::error::DatasetError;
use crate::hash::sha256_hex;
use crate::manifest::VideoManifest;

/// Paths inside a dataset folder.
#[derive(Debug, Clone)]
pub struct Layout {
    /// The dataset folder.
    pub root: PathBuf,
}

impl Layout {
    /// The layout of the folder `root`.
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

    /// Where frame `frame` of a video goes, relative to the folder.
    pub fn image_rel(video_id: &str, frame: usize) -> String {
        format!("images/{video_id}/{frame:06}.jpg")
    }

    /// Where its annotation goes, relative to the folder.
    pub fn annotation_rel(video_id: &str, frame: usize) -> String {
        format!("annotations/{video_id}/{frame:06}.npy")
    }

    /// Where the annotation of frame `frame` from its reconstruction with `paired_frame` waits
    /// while a keep rule may still prefer it to the frame's best-scoring one (`mine --rank-by
    /// fused`); renamed to [`Self::annotation_rel`] or removed at the video's end.
    pub fn annotation_alternative_rel(video_id: &str, frame: usize, paired_frame: usize) -> String {
        format!("annotations/{video_id}/{frame:06}.alt-{paired_frame:06}.npy")
    }

    /// Where the COLMAP model of frame `frame`'s reconstruction goes (`mine
    /// --keep-reconstructions`), relative to the folder.
    pub fn reconstruction_rel(video_id: &str, frame: usize) -> String {
        format!("reconstructions/{video_id}/{frame:06}")
    }

    /// Where every reconstruction of a video goes as QANet records, one JSON line each
    /// (`mine --save-records`), relative to the folder.
    pub fn qanet_records_rel(video_id: &str) -> String {
        format!("qanet-records/{video_id}.jsonl")
    }

    /// `rel` inside the folder.
    pub fn path(&self, rel: &str) -> PathBuf {
        self.root.join(rel)
    }

    /// The folder of the per-video manifests.
    pub fn manifests_dir(&self) -> PathBuf {
        self.root.join("manifests")
    }

    /// The manifest of one video.
    pub fn manifest(&self, video_id: &str) -> PathBuf {
        self.manifests_dir().join(format!("{video_id}.json"))
    }

    /// `run.json`.
    pub fn run_info(&self) -> PathBuf {
        self.root.join("run.json")
    }

    /// `index.csv`.
    pub fn index_csv(&self) -> PathBuf {
        self.root.join("index.csv")
    }

    /// `records.jsonl`.
    pub fn records(&self) -> PathBuf {
        self.root.join("records.jsonl")
    }

    /// `failures.jsonl`.
    pub fn failures(&self) -> PathBuf {
        self.root.join("failures.jsonl")
    }

    /// `report.html`.
    pub fn report(&self) -> PathBuf {
        self.root.join("report.html")
    }

    /// Removes what a killed run may have left of one video's images, annotations, COLMAP
    /// models and QANet records.
    pub fn clear_video(&self, video_id: &str) -> Result<(), DatasetError> {
        let records = self.path(&Self::qanet_records_rel(video_id));
        if records.exists() {
            std::fs::remove_file(&records).map_err(|e| DatasetError::io(&records, e))?;
        }
        for dir in [
            self.root.join("images").join(video_id),
            self.root.join("annotations").join(video_id),
            self.root.join("reconstructions").join(video_id),
        ] {
            if dir.exists() {
                std::fs::remove_dir_all(&dir).map_err(|e| DatasetError::io(&dir, e))?;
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
        let m = crate::manifest::parse_manifest(&bytes).map_err(|e| bad(e.to_string()))?;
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
    pub fn read_manifests(&self) -> Result<ManifestScan, DatasetError> {
        let dir = self.manifests_dir();
        let mut scan = ManifestScan::default();
        if !dir.is_dir() {
            return Ok(scan);
        }
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(|e| DatasetError::io(&dir, e))?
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
    /// The manifest file.
    pub path: PathBuf,
    /// Why it was refused.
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
    /// The usable manifests, sorted by video id.
    pub manifests: Vec<VideoManifest>,
    /// The refused ones.
    pub bad: Vec<BadManifest>,
}
