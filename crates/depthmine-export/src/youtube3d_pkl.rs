//! A mined dataset in the YouTube3D release's own format: the same images, each annotation a
//! protocol-2 pickle of the 5×N array (`<frame>.pkl`) as that release's `YoutubeDataset`
//! reads with `pickle.load`, and an `index.csv` naming image and pickle per line.

use std::path::{Path, PathBuf};

use crate::dataset_entries::read_dataset_entries;
use crate::error::ExportError;
use crate::pickle::numpy_pickle_f32;
use crate::webdataset::{check_annotation, prepare_empty_dir};

/// What an export wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Youtube3dPklSummary {
    /// `OUT/index.csv`.
    pub index: PathBuf,
    /// Images (and pickles) written.
    pub samples: usize,
}

/// Writes `out` (missing or empty): `images/…` (hard links to the dataset's images where the
/// file system allows, copies otherwise), `annotations/….pkl` and `index.csv` (written last,
/// so a reader never sees an index naming a missing file).
pub fn export_youtube3d_pkl(root: &Path, out: &Path) -> Result<Youtube3dPklSummary, ExportError> {
    let entries = read_dataset_entries(root)?;
    prepare_empty_dir(out)?;
    let mut index = String::new();
    for e in &entries {
        let npy = std::fs::read(&e.annotation).map_err(ExportError::io(&e.annotation))?;
        let a = check_annotation(&e.annotation, &npy)?;
        let pkl_rel = match e.annotation_rel.strip_suffix(".npy") {
            Some(stem) => format!("{stem}.pkl"),
            None => format!("{}.pkl", e.annotation_rel),
        };
        depthmine_dataset::write_atomically(&out.join(&pkl_rel), &numpy_pickle_f32(&a.shape, &a.data))?;
        link_or_copy(&e.image, &out.join(&e.image_rel))?;
        index.push_str(&format!("{},{pkl_rel}\n", e.image_rel));
    }
    let index_path = out.join("index.csv");
    depthmine_dataset::write_atomically(&index_path, index.as_bytes())?;
    Ok(Youtube3dPklSummary {
        index: index_path,
        samples: entries.len(),
    })
}

fn link_or_copy(from: &Path, to: &Path) -> Result<(), ExportError> {
    if let Some(dir) = to.parent() {
        std::fs::create_dir_all(dir).map_err(ExportError::io(dir))?;
    }
    if std::fs::hard_link(from, to).is_ok() {
        return Ok(());
    }
    let bytes = std::fs::read(from).map_err(ExportError::io(from))?;
    depthmine_dataset::write_atomically(to, &bytes)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset_entries::tests::tiny_dataset;

    #[test]
    fn every_image_gets_a_pickle_of_its_annotation_and_an_index_line() {
        let root = tiny_dataset("pkl");
        let out = root.join("pkl-out");
        let s = export_youtube3d_pkl(&root, &out).expect("export");
        assert_eq!(s.samples, 2);
        let index = std::fs::read_to_string(&s.index).expect("index");
        assert_eq!(
            index.lines().nth(1),
            Some("images/v-1/000010.jpg,annotations/v-1/000010.pkl")
        );
        let npy = depthmine_dataset::read_npy_f32(&root.join("annotations/v-1/000010.npy")).expect("npy");
        let pkl = std::fs::read(out.join("annotations/v-1/000010.pkl")).expect("pkl");
        assert_eq!(pkl, numpy_pickle_f32(&npy.shape, &npy.data));
        assert_eq!(
            std::fs::read(out.join("images/v-1/000003.jpg")).expect("image"),
            std::fs::read(root.join("images/v-1/000003.jpg")).expect("image")
        );
        std::fs::remove_dir_all(root).ok();
    }
}
