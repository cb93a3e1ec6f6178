//! The images of a mined dataset with their annotation and record, read from its `index.csv`
//! and `records.jsonl`; every path is checked to stay inside the dataset.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use depthmine_dataset::IndexLine;

use crate::error::ExportError;

/// One image of a dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetEntry {
    /// The image's path relative to the dataset root, as `index.csv` gives it.
    pub image_rel: String,
    /// The annotation's path relative to the root.
    pub annotation_rel: String,
    /// The image file.
    pub image: PathBuf,
    /// The annotation (`.npy`) file.
    pub annotation: PathBuf,
    /// Its line of `records.jsonl` (`None` when the dataset has no such file).
    pub record: Option<serde_json::Value>,
}

impl DatasetEntry {
    /// A key naming this image within its dataset, with no dot anywhere: the image path
    /// without its leading `images/` and its extension, dots replaced by `_`, e.g.
    /// `clip-0493a8e6/000001`. WebDataset splits a member name at the first dot of its last
    /// component and Hugging Face `datasets` at the first dot of the whole name, so a dot in a
    /// video id (`my.clip-…`) would split a sample in two. Two images whose keys collide are
    /// refused by [`read_dataset_entries`].
    pub fn key(&self) -> String {
        let rel = self.image_rel.strip_prefix("images/").unwrap_or(&self.image_rel);
        let stem = match rel.rsplit_once('.') {
            Some((stem, ext)) if !ext.contains('/') => stem,
            _ => rel,
        };
        stem.replace('.', "_")
    }
}

/// The entries of the dataset at `root`, in `index.csv` order. A missing image or annotation,
/// a path leaving the dataset or two images with one key is an error naming the line.
pub fn read_dataset_entries(root: &Path) -> Result<Vec<DatasetEntry>, ExportError> {
    let index = root.join("index.csv");
    let text = std::fs::read_to_string(&index).map_err(ExportError::io(&index))?;
    let records = read_records(root)?;
    let mut entries: Vec<DatasetEntry> = Vec::new();
    let mut keys = HashMap::new();
    for line in depthmine_dataset::index_lines(&text, root) {
        let IndexLine {
            line,
            image_rel,
            annotation_rel,
            image,
            annotation,
        } = line.map_err(|e| ExportError::bad(&index, e.to_string()))?;
        let at = |m: String| ExportError::bad(&index, format!("line {line}: {m}"));
        for p in [&image, &annotation] {
            if !p.is_file() {
                return Err(at(format!("{} does not exist", p.display())));
            }
        }
        let entry = DatasetEntry {
            record: records.get(&image_rel).cloned(),
            image_rel,
            annotation_rel,
            image,
            annotation,
        };
        if let Some(first) = keys.insert(entry.key(), line) {
            return Err(at(format!("key {} is also line {first}'s", entry.key())));
        }
        entries.push(entry);
    }
    Ok(entries)
}

fn read_records(root: &Path) -> Result<HashMap<String, serde_json::Value>, ExportError> {
    let path = root.join("records.jsonl");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(HashMap::new()),
        Err(e) => return Err(ExportError::io(&path)(e)),
    };
    let mut out = HashMap::new();
    for (k, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let at = |m: String| ExportError::bad(&path, format!("line {}: {m}", k + 1));
        let v: serde_json::Value = serde_json::from_str(line).map_err(|e| at(e.to_string()))?;
        let image = v
            .get("image_path")
            .and_then(|p| p.as_str())
            .ok_or_else(|| at("no image_path".into()))?
            .to_owned();
        out.insert(image, v);
    }
    Ok(out)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A two-image dataset in a fresh temporary folder.
    pub(crate) fn tiny_dataset(name: &str) -> PathBuf {
        let root = std::env::temp_dir().join(format!("depthmine-export-{name}-{}", std::process::id()));
        std::fs::remove_dir_all(&root).ok();
        for (vid, frame, pairs) in [("v-1", 3, 2usize), ("v-1", 10, 3)] {
            let img = image::RgbImage::from_fn(8, 6, |x, y| image::Rgb([x as u8 * 20, y as u8 * 30, frame as u8]));
            let ip = root.join(format!("images/{vid}/{frame:06}.jpg"));
            std::fs::create_dir_all(ip.parent().expect("dir")).expect("mkdir");
            img.save(&ip).expect("jpg");
            let data: Vec<f32> = (0..5 * pairs)
                .map(|i| if i >= 4 * pairs { 1.0 } else { 0.1 * (i % 7) as f32 })
                .collect();
            let ap = root.join(format!("annotations/{vid}/{frame:06}.npy"));
            std::fs::create_dir_all(ap.parent().expect("dir")).expect("mkdir");
            std::fs::write(&ap, depthmine_dataset::write_npy_f32(&[5, pairs], &data)).expect("npy");
        }
        std::fs::write(
            root.join("index.csv"),
            "images/v-1/000003.jpg,annotations/v-1/000003.npy\nimages/v-1/000010.jpg,annotations/v-1/000010.npy\n",
        )
        .expect("index");
        std::fs::write(
            root.join("records.jsonl"),
            "{\"image_path\":\"images/v-1/000003.jpg\",\"score\":1.5}\n{\"image_path\":\"images/v-1/000010.jpg\",\"score\":2.5}\n",
        )
        .expect("records");
        root
    }

    #[test]
    fn entries_carry_their_records_and_keys() {
        let root = tiny_dataset("entries");
        let e = read_dataset_entries(&root).expect("reads");
        assert_eq!(e.len(), 2);
        assert_eq!(e[1].key(), "v-1/000010");
        let dotted = DatasetEntry {
            image_rel: "images/my.clip-1/000003.jpg".into(),
            ..e[0].clone()
        };
        assert_eq!(dotted.key(), "my_clip-1/000003");
        assert_eq!(e[1].record.as_ref().and_then(|r| r["score"].as_f64()), Some(2.5));
        std::fs::remove_dir_all(root).ok();
    }

    #[test]
    fn paths_leaving_the_dataset_and_missing_files_name_the_line() {
        let root = tiny_dataset("bad");
        std::fs::write(
            root.join("index.csv"),
            "images/v-1/000003.jpg,annotations/v-1/000003.npy\n../x.jpg,a.npy\n",
        )
        .expect("index");
        let e = read_dataset_entries(&root).expect_err("refused").to_string();
        assert!(e.contains("index.csv") && e.contains("line 2"), "{e}");
        std::fs::write(
            root.join("index.csv"),
            "images/v-1/000004.jpg,annotations/v-1/000003.npy\n",
        )
        .expect("index");
        let e = read_dataset_entries(&root).expect_err("refused").to_string();
        assert!(e.contains("does not exist"), "{e}");
        std::fs::remove_dir_all(root).ok();
    }
}
