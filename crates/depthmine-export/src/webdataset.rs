//! A mined dataset as WebDataset tar shards: per image `<key>.jpg`, `<key>.npy` (the 5×N
//! annotation, the dataset's own bytes) and `<key>.json` (its record), in `index.csv` order.
//! Shards are byte-identical for the same dataset: fixed member order, modes, owners and times.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::dataset_entries::{read_dataset_entries, DatasetEntry};
use crate::error::ExportError;

/// How to cut the dataset into shards.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WebDatasetOptions {
    /// Images per tar shard (default 1000, a few hundred MB at 640×360: the size WebDataset's
    /// authors recommend for streaming).
    pub samples_per_shard: usize,
}

impl Default for WebDatasetOptions {
    fn default() -> Self {
        Self {
            samples_per_shard: 1000,
        }
    }
}

/// What an export wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct WebDatasetSummary {
    /// The shards, in order (`shard-000000.tar`, …).
    pub shards: Vec<PathBuf>,
    /// Images written.
    pub samples: usize,
}

/// Writes the dataset at `root` as shards into `out`, which must be missing or empty (so no
/// shard of an earlier export is left beside the new ones).
pub fn export_webdataset(
    root: &Path,
    out: &Path,
    options: &WebDatasetOptions,
) -> Result<WebDatasetSummary, ExportError> {
    if options.samples_per_shard == 0 {
        return Err(ExportError::InvalidOption(
            "samples_per_shard must be at least 1".into(),
        ));
    }
    let entries = read_dataset_entries(root)?;
    prepare_empty_dir(out)?;
    let mut shards = Vec::new();
    for (k, chunk) in entries.chunks(options.samples_per_shard).enumerate() {
        let path = out.join(format!("shard-{k:06}.tar"));
        write_shard(&path, chunk)?;
        shards.push(path);
    }
    depthmine_dataset::sync_dir(out)?;
    Ok(WebDatasetSummary {
        shards,
        samples: entries.len(),
    })
}

/// Creates `out`, or accepts it when it is an empty folder.
pub(crate) fn prepare_empty_dir(out: &Path) -> Result<(), ExportError> {
    if out.exists() {
        let mut it = std::fs::read_dir(out).map_err(ExportError::io(out))?;
        if it.next().is_some() {
            return Err(ExportError::bad(
                out,
                "output folder is not empty (choose a new one, so no file of an earlier export stays)",
            ));
        }
    }
    std::fs::create_dir_all(out).map_err(ExportError::io(out))
}

fn write_shard(path: &Path, entries: &[DatasetEntry]) -> Result<(), ExportError> {
    let tmp = depthmine_dataset::temporary_path(path);
    let result = (|| -> Result<(), ExportError> {
        let file = std::fs::File::create(&tmp).map_err(ExportError::io(&tmp))?;
        let mut tar = tar::Builder::new(std::io::BufWriter::new(file));
        tar.mode(tar::HeaderMode::Deterministic);
        for e in entries {
            let key = e.key();
            let image = std::fs::read(&e.image).map_err(ExportError::io(&e.image))?;
            let npy = std::fs::read(&e.annotation).map_err(ExportError::io(&e.annotation))?;
            check_annotation(&e.annotation, &npy)?;
            let record = e.record.clone().unwrap_or_else(
                || serde_json::json!({ "image_path": e.image_rel, "annotation_path": e.annotation_rel }),
            );
            let json = serde_json::to_vec(&record).map_err(|err| ExportError::bad(&e.annotation, err.to_string()))?;
            let ext = Path::new(&e.image_rel)
                .extension()
                .and_then(|x| x.to_str())
                .unwrap_or("jpg");
            for (name, bytes) in [
                (format!("{key}.{ext}"), &image),
                (format!("{key}.npy"), &npy),
                (format!("{key}.json"), &json),
            ] {
                append(&mut tar, &name, bytes).map_err(ExportError::io(&tmp))?;
            }
        }
        let mut w = tar.into_inner().map_err(ExportError::io(&tmp))?;
        w.flush().map_err(ExportError::io(&tmp))?;
        let f = w.into_inner().map_err(|e| ExportError::io(&tmp)(e.into_error()))?;
        f.sync_all().map_err(ExportError::io(&tmp))?;
        std::fs::rename(&tmp, path).map_err(ExportError::io(path))
    })();
    if result.is_err() {
        std::fs::remove_file(&tmp).ok();
    }
    result
}

fn append<W: Write>(tar: &mut tar::Builder<W>, name: &str, bytes: &[u8]) -> std::io::Result<()> {
    let mut header = tar::Header::new_gnu();
    header.set_size(bytes.len() as u64);
    header.set_mode(0o644);
    header.set_mtime(0);
    header.set_uid(0);
    header.set_gid(0);
    header.set_entry_type(tar::EntryType::Regular);
    tar.append_data(&mut header, name, bytes)
}

/// The annotation must be the 5×N float32 array readers expect; a shard never carries a
/// broken one silently.
pub(crate) fn check_annotation(path: &Path, npy: &[u8]) -> Result<depthmine_dataset::NpyArray, ExportError> {
    let a = depthmine_dataset::parse_npy_f32(npy).map_err(|e| ExportError::bad(path, e.to_string()))?;
    if a.annotation_pairs().is_none() {
        return Err(ExportError::bad(path, format!("shape {:?} is not 5×N", a.shape)));
    }
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset_entries::tests::tiny_dataset;

    fn members(path: &Path) -> Vec<(String, u64)> {
        let mut a = tar::Archive::new(std::fs::File::open(path).expect("open"));
        a.entries()
            .expect("entries")
            .map(|e| {
                let e = e.expect("entry");
                (
                    e.path().expect("path").display().to_string(),
                    e.header().mtime().expect("mtime"),
                )
            })
            .collect()
    }

    #[test]
    fn shards_hold_three_members_per_image_in_order_and_repeat_byte_for_byte() {
        let root = tiny_dataset("wds");
        let out = root.join("wds-out");
        let s = export_webdataset(&root, &out, &WebDatasetOptions { samples_per_shard: 1 }).expect("export");
        assert_eq!((s.samples, s.shards.len()), (2, 2));
        let m = members(&s.shards[1]);
        let names: Vec<&str> = m.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["v-1/000010.jpg", "v-1/000010.npy", "v-1/000010.json"]);
        assert!(m.iter().all(|(_, t)| *t == 0));
        let again = root.join("wds-again");
        export_webdataset(&root, &again, &WebDatasetOptions { samples_per_shard: 1 }).expect("export");
        for k in 0..2 {
            let name = format!("shard-{k:06}.tar");
            assert_eq!(
                std::fs::read(out.join(&name)).expect("a"),
                std::fs::read(again.join(&name)).expect("b")
            );
        }
        // Not into a folder that already holds files.
        assert!(export_webdataset(&root, &out, &WebDatasetOptions::default()).is_err());
        std::fs::remove_dir_all(root).ok();
    }

    #[test]
    fn a_broken_annotation_is_named_and_leaves_no_shard() {
        let root = tiny_dataset("wds-bad");
        std::fs::write(root.join("annotations/v-1/000010.npy"), b"\x93NUMPY garbage").expect("write");
        let out = root.join("out");
        let e = export_webdataset(&root, &out, &WebDatasetOptions::default())
            .expect_err("refused")
            .to_string();
        assert!(e.contains("000010.npy"), "{e}");
        assert_eq!(std::fs::read_dir(&out).expect("dir").count(), 0);
        std::fs::remove_dir_all(root).ok();
    }
}
