//! Reading and writing matches files, with the file named in every error.

use std::path::Path;

use anyhow::{Context, Result};
use depthmine_geometry::MatchesFile;

pub fn read_matches(path: &Path) -> Result<MatchesFile> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    MatchesFile::parse(&text).with_context(|| format!("{}", path.display()))
}

pub fn write_matches(path: &Path, file: &MatchesFile) -> Result<()> {
    crate::atomic::write_atomically(path, file.to_json().as_bytes())
}
