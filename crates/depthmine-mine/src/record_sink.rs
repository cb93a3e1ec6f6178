//! `mine --save-records`: every reconstruction of a video, kept or not, as one line of QANet
//! record JSON (the `qanet build-set` format, without GT) in `qanet-records/<video_id>.jsonl`.
//! The lines are streamed to a temporary file while the video is mined (memory does not grow
//! with the video) and renamed into place when it is done, so the file is whole or absent.
//! Such a file can be scored with another model (`qanet score`), pseudo-labelled by
//! cross-reconstruction consistency (`qanet train --pseudo`), or mined again without SIFT
//! (`mine --reconstructions`).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use depthmine_dataset::{sync_dir, temporary_path, ReconstructionRecord};

use crate::error::MineError;

/// An open records file of one video.
pub(crate) struct RecordSink {
    path: PathBuf,
    tmp: PathBuf,
    out: BufWriter<File>,
}

impl RecordSink {
    /// Starts `path` (its folder is created), writing to a temporary name beside it.
    pub(crate) fn create(path: &Path) -> Result<Self, MineError> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| MineError::io(dir, e))?;
        }
        let tmp = temporary_path(path);
        let file = File::create(&tmp).map_err(|e| MineError::io(&tmp, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            out: BufWriter::new(file),
        })
    }

    /// Appends one record.
    pub(crate) fn write(&mut self, record: &ReconstructionRecord) -> Result<(), MineError> {
        let line = serde_json::to_string(record).map_err(|e| MineError::Format {
            path: self.path.clone(),
            message: format!("cannot encode a record: {e}"),
        })?;
        writeln!(self.out, "{line}").map_err(|e| MineError::io(&self.tmp, e))
    }

    /// Flushes, syncs and renames the file into place.
    pub(crate) fn finish(self) -> Result<(), MineError> {
        let Self { path, tmp, out } = self;
        let file = out.into_inner().map_err(|e| MineError::io(&tmp, e.into_error()))?;
        file.sync_all().map_err(|e| MineError::io(&tmp, e))?;
        std::fs::rename(&tmp, &path).map_err(|e| MineError::io(&path, e))?;
        match path.parent() {
            Some(dir) => sync_dir(dir).map_err(MineError::from),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_appears_only_when_finished_and_reads_back() {
        let dir = std::env::temp_dir().join(format!("depthmine-record-sink-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        let path = dir.join("qanet-records").join("v-1.jsonl");
        let record = crate::external::tests::record("v-1", [3, 9]);
        let mut sink = RecordSink::create(&path).expect("create");
        sink.write(&record).expect("write");
        sink.write(&record).expect("write");
        assert!(!path.exists(), "not before finish");
        sink.finish().expect("finish");
        let text = std::fs::read(&path).expect("read");
        let back: Vec<ReconstructionRecord> = depthmine_dataset::parse_records_jsonl(&text)
            .expect("parses")
            .into_iter()
            .map(|(_, r)| r)
            .collect();
        assert_eq!(back, vec![record.clone(), record]);
        let leftovers = std::fs::read_dir(path.parent().expect("dir")).expect("ls").count();
        assert_eq!(leftovers, 1, "no temporary file left");
        std::fs::remove_dir_all(&dir).ok();
    }
}
