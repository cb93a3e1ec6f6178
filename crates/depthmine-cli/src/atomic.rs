//! Atomic file output for the commands: the library's write-then-rename, with anyhow context.

use std::path::Path;

use anyhow::Result;

pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(depthmine_dataset::write_atomically(path, bytes)?)
}
