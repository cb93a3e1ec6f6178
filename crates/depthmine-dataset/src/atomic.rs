//! Atomic, durable file output: write a temporary name in the target's folder, fsync it,
//! rename it over the target, fsync the folder (so after a power loss the rename is either
//! there with the file's bytes, or not there at all), and the clean-up of temporaries that a
//! killed writer left behind.
//!
//! Temporary names carry the host name, the process id and a per-process random nonce, so
//! writers in different containers on shared storage (all PID 1) never pick the same name.

use std::collections::hash_map::RandomState;
use std::hash::{BuildHasher, Hasher};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use crate::error::DatasetError;

/// Every temporary name ends so (and starts with a dot); [`clean_temporaries`] removes them.
pub const TEMP_SUFFIX: &str = ".tmp";

/// `host-pid-nonce`: unique to this process among all hosts sharing a file system.
fn writer_tag() -> &'static str {
    static TAG: OnceLock<String> = OnceLock::new();
    TAG.get_or_init(|| {
        let host: String = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .or_else(|_| std::env::var("HOSTNAME"))
            .unwrap_or_default()
            .trim()
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' })
            .take(32)
            .collect();
        // RandomState is seeded from the OS per process: a nonce without a dependency.
        let mut h = RandomState::new().build_hasher();
        h.write_u32(std::process::id());
        let nonce = h.finish();
        format!(
            "{}-{}-{nonce:016x}",
            if host.is_empty() { "host" } else { &host },
            std::process::id()
        )
    })
}

/// A fresh temporary name beside `path`.
pub fn temporary_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.{}-{k}{TEMP_SUFFIX}", writer_tag()))
}

/// Fsyncs a folder, so that renames and new entries in it survive a power loss.
pub fn sync_dir(dir: &Path) -> Result<(), DatasetError> {
    // Opening a folder read-only and fsyncing it is how POSIX makes its entries durable.
    let f = std::fs::File::open(dir).map_err(|e| DatasetError::io(dir, e))?;
    f.sync_all().map_err(|e| DatasetError::io(dir, e))
}

/// Writes `bytes` to `path` so that a reader sees the old file or the whole new one, never a
/// part, and the new one survives a power loss once this returns; creates the parent folder.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    let err = |e| DatasetError::io(path, e);
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(err)?;
    let tmp = temporary_path(path);
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        std::fs::remove_file(&tmp).ok();
    }
    result.map_err(err)?;
    sync_dir(parent)
}

/// Removes every temporary file (`temporary_path`'s `.NAME.….tmp`) below `root` and returns
/// how many. Call it only while holding the folder's lock: then no live writer owns them.
pub fn clean_temporaries(root: &Path) -> Result<usize, DatasetError> {
    let mut removed = 0;
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let entries = match std::fs::read_dir(&dir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(DatasetError::io(&dir, e)),
        };
        for entry in entries {
            let entry = entry.map_err(|e| DatasetError::io(&dir, e))?;
            let kind = entry.file_type().map_err(|e| DatasetError::io(entry.path(), e))?;
            let name = entry.file_name();
            let name = name.to_string_lossy();
            if kind.is_dir() {
                stack.push(entry.path());
            } else if kind.is_file() && name.starts_with('.') && name.ends_with(TEMP_SUFFIX) {
                std::fs::remove_file(entry.path()).map_err(|e| DatasetError::io(entry.path(), e))?;
                removed += 1;
            }
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("depthmine-atomic-{name}-{}", std::process::id()));
        std::fs::remove_dir_all(&d).ok();
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn temporary_names_are_unique_and_name_the_host_and_process() {
        let a = temporary_path(Path::new("/x/manifest.json"));
        let b = temporary_path(Path::new("/x/manifest.json"));
        assert_ne!(a, b);
        let name = a.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(".manifest.json.") && name.ends_with(".tmp"), "{name}");
        assert!(name.contains(&format!("-{}-", std::process::id())), "{name}");
    }

    #[test]
    fn writes_replace_whole_files_and_leave_no_temporary() {
        let d = scratch("write");
        let p = d.join("sub/f.txt");
        write_atomically(&p, b"one").unwrap();
        write_atomically(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let left: Vec<_> = std::fs::read_dir(d.join("sub")).unwrap().collect();
        assert_eq!(left.len(), 1);
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn orphaned_temporaries_are_cleaned_and_nothing_else() {
        let d = scratch("clean");
        std::fs::create_dir_all(d.join("images/v")).unwrap();
        std::fs::write(d.join("images/v/.000001.jpg.otherhost-1-ab-0.tmp"), b"half").unwrap();
        std::fs::write(d.join(".index.csv.h-7-cd-3.tmp"), b"half").unwrap();
        std::fs::write(d.join("images/v/000001.jpg"), b"whole").unwrap();
        std::fs::write(d.join("notes.tmp"), b"a user's file").unwrap();
        assert_eq!(clean_temporaries(&d).unwrap(), 2);
        assert!(d.join("images/v/000001.jpg").is_file());
        assert!(d.join("notes.tmp").is_file());
        assert_eq!(clean_temporaries(&d).unwrap(), 0);
        std::fs::remove_dir_all(&d).ok();
    }
}
