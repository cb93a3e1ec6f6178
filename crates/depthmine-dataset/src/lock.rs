//! An exclusive lock on an output folder: one writer per dataset.
//!
//! The lock is an advisory `flock` on `DIR/.depthmine.lock` (on NFS the kernel maps it to a
//! POSIX byte-range lock, which NFS servers honour), released when the process ends however it
//! ends, so a killed run never leaves a stale lock. The file itself stays: removing it would let
//! a third writer lock a new file while the second still holds the old one.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use crate::error::DatasetError;

/// The lock file's name inside the folder.
pub const LOCK_FILE: &str = ".depthmine.lock";

/// Held while it lives; dropping it releases the folder.
#[derive(Debug)]
pub struct FolderLock {
    file: File,
    path: PathBuf,
}

impl FolderLock {
    /// Locks `dir` (created if missing) for `purpose` (e.g. "mine"), or fails at once with
    /// [`DatasetError::Locked`] naming the holder when another process has it.
    pub fn acquire(dir: &Path, purpose: &str) -> Result<FolderLock, DatasetError> {
        std::fs::create_dir_all(dir).map_err(|e| DatasetError::io(dir, e))?;
        let path = dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| DatasetError::io(&path, e))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                file.read_to_string(&mut holder).ok();
                let holder = holder.trim();
                return Err(DatasetError::Locked {
                    path: dir.into(),
                    holder: format!(
                        "another depthmine process is writing to this folder ({}); wait for it to finish or use another --out",
                        if holder.is_empty() { "holder unknown" } else { holder }
                    ),
                });
            }
            Err(TryLockError::Error(e)) => return Err(DatasetError::io(&path, e)),
        }
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
        let text = format!("{purpose} by pid {} on {}\n", std::process::id(), host.trim());
        // Who holds it, for the next writer's message; the lock, not this text, is what counts.
        (|| -> std::io::Result<()> {
            file.set_len(0)?;
            file.rewind()?;
            file.write_all(text.as_bytes())?;
            file.flush()
        })()
        .map_err(|e| DatasetError::io(&path, e))?;
        Ok(FolderLock { file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        self.file.unlock().ok();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_fails_at_once_and_names_the_holder() {
        let d = std::env::temp_dir().join(format!("depthmine-lock-{}", std::process::id()));
        std::fs::remove_dir_all(&d).ok();
        let first = FolderLock::acquire(&d, "mine").unwrap();
        // flock locks belong to the open file description: a second open in this process
        // conflicts like another process would.
        let e = FolderLock::acquire(&d, "merge").unwrap_err().to_string();
        assert!(
            e.contains("another depthmine process") && e.contains("mine by pid"),
            "{e}"
        );
        drop(first);
        let again = FolderLock::acquire(&d, "merge").unwrap();
        assert!(again.path().ends_with(LOCK_FILE));
        drop(again);
        std::fs::remove_dir_all(&d).ok();
    }
}
