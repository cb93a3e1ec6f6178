//! Reading and writing matches files, with the file named in every error.

use std::path::Path;

use anyhow::{Context, Result};
use depthmine_geometry::MatchesFile;

pub fn read_matches(path: &Path) -> Result<MatchesFile> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let file = MatchesFile::parse(&text).with_context(|| format!("{}", path.display()))?;
    let in_margin = file.count_in_margin();
    if in_margin > 0 {
        tracing::info!(
            "{}: {in_margin} matches lie just outside the image (within {} px): kept",
            path.display(),
            depthmine_geometry::IMAGE_MARGIN_PX
        );
    }
    Ok(file)
}

pub fn write_matches(path: &Path, file: &MatchesFile) -> Result<()> {
    Ok(depthmine_dataset::write_atomically(path, file.to_json().as_bytes())?)
}
