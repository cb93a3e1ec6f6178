//! Helpers shared by the CLI test binaries (each uses a subset, hence `dead_code`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

/// Runs the `depthmine` binary under test.
pub fn depthmine(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_depthmine"))
        .args(args)
        .output()
        .expect("run depthmine")
}

/// Starts the `depthmine` binary under test in the background, its output discarded.
pub fn spawn_quiet(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_depthmine"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn depthmine")
}

/// A fresh, empty temporary folder for one test.
pub fn tmp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("depthmine-cli-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("tmp dir");
    dir
}

pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The stdout of a successful run (panics with its output otherwise).
pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// stdout parsed as JSON.
pub fn json(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {}", String::from_utf8_lossy(&out.stdout)))
}

/// The camera line of a COLMAP text model's `cameras.txt`, split at spaces.
pub fn colmap_camera(model: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(model.join("cameras.txt")).expect("cameras.txt");
    let line = text.lines().find(|l| !l.starts_with('#')).expect("a camera line");
    line.split(' ').map(str::to_owned).collect()
}

/// The rotation matrix of a unit quaternion (Hamilton convention), normalised first.
pub fn rotation_of_quaternion(w: f64, x: f64, y: f64, z: f64) -> [[f64; 3]; 3] {
    let n = (x * x + y * y + z * z + w * w).sqrt();
    let (x, y, z, w) = (x / n, y / n, z / n, w / n);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}
