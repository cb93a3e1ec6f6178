//! The one place that decides whether a path read from a dataset file may be followed.
//!
//! Manifests, `index.csv`, `records.jsonl` and shard folders come from other jobs, other users
//! or the internet: a path in them is data, not a command. A path is accepted only when it is
//! relative, has no `..` (and no empty or drive-letter component), and, once joined to its root,
//! does not leave that root through a symbolic link either. A video id must be a plain file name.

use std::path::{Component, Path, PathBuf};

/// Why a path from a dataset file was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unsafe path {value:?}: {why}")]
pub struct UnsafePath {
    /// The path as read.
    pub value: String,
    /// What is wrong with it.
    pub why: &'static str,
}

/// Longest video id accepted (a folder name on every file system).
const MAX_NAME_BYTES: usize = 128;

fn refuse(value: &str, why: &'static str) -> UnsafePath {
    UnsafePath {
        value: value.into(),
        why,
    }
}

/// Checks that `value` is a relative path that cannot climb out of the folder it is joined to.
pub fn check_relative(value: &str) -> Result<(), UnsafePath> {
    if value.is_empty() {
        return Err(refuse(value, "empty"));
    }
    if value.contains('\0') {
        return Err(refuse(value, "contains a NUL byte"));
    }
    if value.starts_with('/') || value.starts_with('\\') {
        return Err(refuse(value, "absolute"));
    }
    // Windows spellings too, so a dataset written there is checked the same way here.
    for part in value.split(['/', '\\']) {
        match part {
            ".." => return Err(refuse(value, "climbs out with '..'")),
            p if p.len() >= 2 && p.as_bytes()[1] == b':' => return Err(refuse(value, "has a drive letter")),
            _ => {}
        }
    }
    if !Path::new(value)
        .components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return Err(refuse(value, "not a plain relative path"));
    }
    Ok(())
}

/// `root/value` after [`check_relative`]; where both exist, also checks that the resolved
/// path (symbolic links followed) is still inside the resolved root.
pub fn join_inside(root: &Path, value: &str) -> Result<PathBuf, UnsafePath> {
    check_relative(value)?;
    let joined = root.join(value);
    if let (Ok(real_root), Ok(real)) = (root.canonicalize(), joined.canonicalize()) {
        if !real.starts_with(&real_root) {
            return Err(refuse(value, "leads outside its folder through a symbolic link"));
        }
    }
    Ok(joined)
}

/// Checks that `value` can be used as one file or folder name: ASCII letters, digits, `-`, `_`
/// and `.`, not starting with `.`, at most 128 bytes.
pub fn check_file_name(value: &str) -> Result<(), UnsafePath> {
    if value.is_empty() {
        return Err(refuse(value, "empty name"));
    }
    if value.len() > MAX_NAME_BYTES {
        return Err(refuse(value, "name longer than 128 bytes"));
    }
    if value.starts_with('.') {
        return Err(refuse(value, "name starts with '.'"));
    }
    if !value.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b)) {
        return Err(refuse(value, "name has characters other than A-Z a-z 0-9 - _ ."));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_relative_paths_pass() {
        for ok in ["images/clip-1a2b/000001.jpg", "./a.npy", "a/./b", "x"] {
            assert_eq!(check_relative(ok), Ok(()), "{ok}");
        }
    }

    #[test]
    fn escapes_are_refused() {
        for bad in [
            "../../victim.txt",
            "images/../../x",
            "/etc/passwd",
            "\\\\server\\share",
            "C:/Windows",
            "a\\..\\..\\b",
            "",
            "a\0b",
        ] {
            assert!(check_relative(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn names_are_plain() {
        assert_eq!(check_file_name("walk-0f3a9c21"), Ok(()));
        for bad in ["", "..", ".hidden", "a/b", "a b", "ü", &"x".repeat(129)] {
            assert!(check_file_name(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[cfg(unix)]
    #[test]
    fn symbolic_links_out_of_the_root_are_refused() {
        let base = std::env::temp_dir().join(format!("depthmine-safe-path-{}", std::process::id()));
        let root = base.join("root");
        let outside = base.join("outside");
        std::fs::create_dir_all(&root).unwrap();
        std::fs::create_dir_all(&outside).unwrap();
        std::fs::write(outside.join("secret.txt"), b"x").unwrap();
        std::fs::write(root.join("inside.txt"), b"x").unwrap();
        let link = root.join("images");
        std::fs::remove_file(&link).ok();
        std::os::unix::fs::symlink(&outside, &link).unwrap();
        assert!(join_inside(&root, "inside.txt").is_ok());
        let e = join_inside(&root, "images/secret.txt").unwrap_err();
        assert!(e.why.contains("symbolic link"), "{e}");
        std::fs::remove_dir_all(&base).ok();
    }
}
