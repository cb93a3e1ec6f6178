//! Reconstructions made elsewhere (another SfM tool, an earlier run) fed to the miner in place
//! of its own two-view step: a JSON-lines file of [`ReconstructionRecord`]s, one per frame pair.
//! The miner then decodes, scores, filters, picks and samples relative depth exactly as for its
//! own reconstructions, so two sources can be compared on the same frame pairs (YT_Col).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use depthmine_dataset::ReconstructionRecord;

use crate::error::MineError;
use depthmine_dataset::sha256_hex;
use depthmine_dataset::Layout;

/// Where the miner's reconstructions come from.
#[derive(Debug, Clone, Default)]
pub enum Reconstructor {
    /// depthmine's own SIFT → matches → two-view pipeline (the default).
    #[default]
    TwoView,
    /// Records read from a file; a planned pair without one is rejected as `not_in_records`.
    Records(ExternalRecords),
}

impl Reconstructor {
    /// What goes into the run's options fingerprint: a folder mined from other records is
    /// refused like one mined with other options.
    pub fn fingerprint(&self) -> String {
        match self {
            Reconstructor::TwoView => "two-view".into(),
            Reconstructor::Records(r) => format!("records sha256={}", r.sha256),
        }
    }

    /// Refuses a run in which records would be matched to an input by a file name that two
    /// inputs share (`a/clip.mp4` and `b/clip.mp4` would both get `clip.mp4`'s records).
    pub fn check_inputs<'a>(&self, inputs: impl Iterator<Item = &'a Path>) -> Result<(), MineError> {
        let Reconstructor::Records(records) = self else {
            return Ok(());
        };
        let mut by_name: HashMap<String, Vec<&Path>> = HashMap::new();
        for input in inputs {
            if let Some(name) = input.file_name() {
                by_name
                    .entry(name.to_string_lossy().into_owned())
                    .or_default()
                    .push(input);
            }
        }
        let mut shared: Vec<(&String, &Vec<&Path>)> = by_name
            .iter()
            .filter(|(name, paths)| paths.len() > 1 && records.by_sequence.contains_key(*name))
            .collect();
        shared.sort();
        if let Some((name, paths)) = shared.first() {
            let list: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
            return Err(MineError::Format {
                path: records.path.clone(),
                message: format!(
                    "records name their sequence {name:?}, a file name that several inputs share ({}); name each by its path or video id",
                    list.join(", ")
                ),
            });
        }
        Ok(())
    }
}

/// Records keyed by sequence, then by (first frame, second frame).
#[derive(Debug, Clone)]
pub struct ExternalRecords {
    by_sequence: HashMap<String, HashMap<(u32, u32), ReconstructionRecord>>,
    /// How many records the file holds.
    len: usize,
    /// The records file.
    pub path: PathBuf,
    /// Its SHA-256 (part of the run's fingerprint).
    pub sha256: String,
}

impl ExternalRecords {
    /// Reads a JSON-lines file (blank lines skipped). A record's `sequence` names its input:
    /// the path as given to the miner, the input's file name, or its video id.
    pub fn read(path: &Path) -> Result<Self, MineError> {
        let bytes = std::fs::read(path).map_err(|e| MineError::io(path, e))?;
        let records = depthmine_dataset::parse_records_jsonl(&bytes).map_err(|e| MineError::Format {
            path: path.into(),
            message: e.to_string(),
        })?;
        let mut by_sequence: HashMap<String, HashMap<(u32, u32), ReconstructionRecord>> = HashMap::new();
        let len = records.len();
        for (line, record) in records {
            let frames = (record.frames[0], record.frames[1]);
            let pairs = by_sequence.entry(record.sequence.clone()).or_default();
            if pairs.insert(frames, record).is_some() {
                return Err(MineError::Format {
                    path: path.into(),
                    message: format!("line {line}: a second record of the same sequence and frames"),
                });
            }
        }
        Ok(Self {
            by_sequence,
            len,
            path: path.into(),
            sha256: sha256_hex(&bytes),
        })
    }

    /// How many records the file holds.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the file holds none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The records of `input` (`video_id` = [`Layout::video_id`] of it), found once per video
    /// under the names a record may give it, in this order: the path as given, the canonical
    /// path, the file name (see [`Reconstructor::check_inputs`]), the video id.
    pub fn of_input(&self, input: &Path, video_id: &str) -> InputRecords<'_> {
        let names = [
            Some(input.to_string_lossy().into_owned()),
            std::fs::canonicalize(input)
                .ok()
                .map(|p| p.to_string_lossy().into_owned()),
            input.file_name().map(|n| n.to_string_lossy().into_owned()),
            Some(video_id.to_string()),
        ];
        InputRecords {
            by_name: names
                .into_iter()
                .flatten()
                .filter_map(|name| self.by_sequence.get(&name))
                .collect(),
        }
    }

    /// The record of frames (first, second) of `input`, if the file has one (see
    /// [`ExternalRecords::of_input`]; a video's pairs are better looked up through that).
    pub fn get(&self, input: &Path, first: usize, second: usize) -> Option<&ReconstructionRecord> {
        self.of_input(input, &Layout::video_id(input)).get(first, second)
    }
}

/// One input's records ([`ExternalRecords::of_input`]): a lookup per pair without path work.
#[derive(Debug, Clone)]
pub struct InputRecords<'a> {
    /// The record groups of the names the input matched, in priority order.
    by_name: Vec<&'a HashMap<(u32, u32), ReconstructionRecord>>,
}

impl<'a> InputRecords<'a> {
    /// The record of frames (first, second), if any name of the input has one.
    pub fn get(&self, first: usize, second: usize) -> Option<&'a ReconstructionRecord> {
        let (Ok(a), Ok(b)) = (u32::try_from(first), u32::try_from(second)) else {
            return None;
        };
        self.by_name.iter().find_map(|pairs| pairs.get(&(a, b)))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use depthmine_dataset::TimingsRecord;

    /// A record without points of `sequence`'s `frames` (also used by `record_sink`'s tests).
    pub(crate) fn record(sequence: &str, frames: [u32; 2]) -> ReconstructionRecord {
        ReconstructionRecord {
            sequence: sequence.into(),
            frames,
            width: 64,
            height: 48,
            focal_px: 60.0,
            focal_observable: true,
            mean_reproj_error_px: 0.2,
            num_matches: 0,
            points: Vec::new(),
            gt_quality: None,
            scenario: None,
            timings_ms: TimingsRecord::default(),
        }
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("depthmine-external-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn write(dir: &Path, lines: &[String]) -> PathBuf {
        let path = dir.join("records.jsonl");
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
        path
    }

    #[test]
    fn records_are_found_by_path_file_name_or_video_id() {
        let dir = scratch("found");
        let input = Path::new("/data/clips/walk.mp4");
        let lines = [
            serde_json::to_string(&record("walk.mp4", [3, 9])).unwrap(),
            serde_json::to_string(&record("/data/clips/walk.mp4", [10, 20])).unwrap(),
            serde_json::to_string(&record(&Layout::video_id(input), [21, 30])).unwrap(),
            String::new(),
        ];
        let r = ExternalRecords::read(&write(dir.as_path(), &lines)).unwrap();
        assert_eq!(r.len(), 3);
        assert_eq!(r.get(input, 3, 9).unwrap().frames, [3, 9]);
        assert_eq!(r.get(input, 10, 20).unwrap().frames, [10, 20]);
        assert_eq!(r.get(input, 21, 30).unwrap().frames, [21, 30]);
        assert!(r.get(input, 9, 3).is_none());
        assert!(r.get(Path::new("/data/clips/run.mp4"), 3, 9).is_none());
        assert_eq!(r.sha256.len(), 64);
        // Resolved once per video, the input finds the same records.
        let of_input = r.of_input(input, &Layout::video_id(input));
        for frames in [[3, 9], [10, 20], [21, 30]] {
            assert_eq!(
                of_input.get(frames[0] as usize, frames[1] as usize).unwrap().frames,
                frames
            );
        }
        assert!(of_input.get(9, 3).is_none());
    }

    /// A pair recorded under two of an input's names: the path as given wins over the file name.
    #[test]
    fn the_path_as_given_wins_over_the_file_name() {
        let dir = scratch("priority");
        let input = Path::new("/data/clips/walk.mp4");
        let mut by_path = record("/data/clips/walk.mp4", [3, 9]);
        by_path.num_matches = 111;
        let mut by_name = record("walk.mp4", [3, 9]);
        by_name.num_matches = 222;
        let lines = [
            serde_json::to_string(&by_name).unwrap(),
            serde_json::to_string(&by_path).unwrap(),
        ];
        let r = ExternalRecords::read(&write(dir.as_path(), &lines)).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r.of_input(input, "walk-00000000").get(3, 9).unwrap().num_matches, 111);
        let other = Path::new("/elsewhere/walk.mp4");
        assert_eq!(r.of_input(other, "walk-11111111").get(3, 9).unwrap().num_matches, 222);
    }

    #[test]
    fn bad_lines_and_duplicates_are_named() {
        let dir = scratch("bad");
        let good = serde_json::to_string(&record("a", [0, 5])).unwrap();
        let e = ExternalRecords::read(&write(dir.as_path(), &[good.clone(), "{\"sequence\": 3}".into()]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("records.jsonl") && e.contains("line 2"), "{e}");
        let e = ExternalRecords::read(&write(dir.as_path(), &[good.clone(), good]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("second record"), "{e}");
        let e = ExternalRecords::read(&dir.as_path().join("missing.jsonl"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing.jsonl"), "{e}");
    }

    /// Issue #12, finding 5: records named by a bare file name went to every input of that name.
    #[test]
    fn a_file_name_shared_by_two_inputs_is_refused() {
        let dir = scratch("ambiguous");
        let lines = [serde_json::to_string(&record("clip.mp4", [0, 5])).unwrap()];
        let r = Reconstructor::Records(ExternalRecords::read(&write(dir.as_path(), &lines)).unwrap());
        let (a, b) = (Path::new("a/clip.mp4"), Path::new("b/clip.mp4"));
        let e = r.check_inputs([a, b].into_iter()).unwrap_err().to_string();
        assert!(e.contains("several inputs share") && e.contains("a/clip.mp4"), "{e}");
        assert!(r.check_inputs([a, Path::new("b/other.mp4")].into_iter()).is_ok());
        let by_path = [
            serde_json::to_string(&record("a/clip.mp4", [0, 5])).unwrap(),
            serde_json::to_string(&record("b/clip.mp4", [0, 5])).unwrap(),
        ];
        let r = Reconstructor::Records(ExternalRecords::read(&write(dir.as_path(), &by_path)).unwrap());
        assert!(r.check_inputs([a, b].into_iter()).is_ok());
    }
}
