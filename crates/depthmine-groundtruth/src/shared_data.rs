//! Locating the real data sets of `shared/data` (tests and benchmarks read them in place).

use std::path::{Path, PathBuf};

/// `$DEPTHMINE_SHARED_DATA` if set, else the first `shared/data` found walking up from `start`.
pub fn locate_shared_data(start: &Path) -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("DEPTHMINE_SHARED_DATA") {
        let dir = PathBuf::from(dir);
        return dir.is_dir().then_some(dir);
    }
    start
        .ancestors()
        .map(|a| a.join("shared").join("data"))
        .find(|p| p.join("README.md").is_file())
}
