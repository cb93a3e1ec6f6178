//! Issue #12 through the binary: files from other jobs cannot make depthmine write outside its
//! folder, panic, shard silently, share a folder with another writer, or resume the wrong run.
//! Every input here is cheap (missing videos, hand-written manifests), so no video is decoded.

mod common;
use common::{depthmine, s, tmp_dir};

use std::path::Path;
use std::process::Command;

fn code(o: &std::process::Output) -> Option<i32> {
    o.status.code()
}

fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A shard folder written by hand: a run.json and one manifest whose paths are `image_path`.
fn forged_shard(dir: &Path, video_id: &str, image_path: &str) {
    std::fs::create_dir_all(dir.join("manifests")).expect("dir");
    std::fs::write(
        dir.join("run.json"),
        r#"{"depthmine_version": "0.1.0", "options_sha256": "x", "options": "x", "model_sha256": "y", "threshold": 2.63}"#,
    )
    .expect("run.json");
    let record = serde_json::json!({
        "image_path": image_path, "annotation_path": image_path, "video": "v.mp4", "video_id": video_id,
        "frame": 0, "paired_frame": 4, "score": 3.0, "focal_px": 500.0, "focal_observable": true,
        "num_matches": 100, "num_inliers": 90, "num_pairs": 1, "width": 64, "height": 48,
        "timings_ms": {"features": 0.0, "matching": 0.0, "two_view": 0.0, "scoring": 0.0},
        "annotation_sha256": "z", "depthmine_version": "0.1.0", "model_sha256": "y"
    });
    let manifest = serde_json::json!({
        "input": "v.mp4", "video_id": video_id, "status": "done", "reason": null,
        "stats": {
            "frames_decoded": 10, "width": 64, "height": 48, "shots": [], "pairs_planned": 1, "pairs": [],
            "frames_with_features": 2, "rejections": {}, "reconstructions": 1, "scores": [3.0], "kept": 1,
            "images": 1, "point_pairs": 1,
            "timings_ms": {"shots": 0.0, "decode": 0.0, "features": 0.0, "matching": 0.0, "two_view": 0.0,
                           "scoring": 0.0, "writing": 0.0, "total": 0.0}
        },
        "images": [record]
    });
    std::fs::write(
        dir.join("manifests")
            .join(format!("{}.json", video_id.replace('/', "_"))),
        manifest.to_string(),
    )
    .expect("manifest");
}

/// Finding 1: an `image_path` of `../../victim.txt` was copied out of the merged folder and
/// written into its index.
#[test]
fn merge_refuses_paths_that_leave_the_folder() {
    let dir = tmp_dir("merge-escape");
    let shard = dir.join("pkg/shard0");
    forged_shard(&shard, "v-00000000", "../../victim.txt");
    std::fs::write(dir.join("pkg/victim.txt"), b"planted").expect("victim source");
    let out = dir.join("out/ds");
    let o = depthmine(&["merge", s(&shard), "--out", s(&out)]);
    assert_eq!(code(&o), Some(3), "{}", text(&o));
    assert!(
        text(&o).contains("unsafe path") && text(&o).contains("victim.txt"),
        "{}",
        text(&o)
    );
    assert!(!dir.join("victim.txt").exists() && !dir.join("out/victim.txt").exists());
    let index = std::fs::read_to_string(out.join("index.csv")).expect("index");
    assert!(index.is_empty(), "{index}");
    // A video id that is not a plain name is refused too.
    let shard2 = dir.join("pkg/shard1");
    forged_shard(&shard2, "../evil", "images/../evil/000000.jpg");
    let o = depthmine(&["merge", s(&shard2), "--out", s(&out)]);
    assert_eq!(code(&o), Some(3), "{}", text(&o));
    assert!(!dir.join("out/evil").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// Finding 2: a `.npy` whose shape lies made `view` panic (exit 101).
#[test]
fn view_of_a_lying_npy_is_an_error_not_a_panic() {
    let dir = tmp_dir("view-npy");
    std::fs::create_dir_all(dir.join("images/v")).expect("dir");
    std::fs::create_dir_all(dir.join("annotations/v")).expect("dir");
    image::RgbImage::new(8, 8)
        .save(dir.join("images/v/000000.jpg"))
        .expect("jpg");
    let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (5, 3689348814741910324), }\n";
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    npy.extend_from_slice(&(header.len() as u16).to_le_bytes());
    npy.extend_from_slice(header.as_bytes());
    npy.extend_from_slice(&[0u8; 16]);
    std::fs::write(dir.join("annotations/v/000000.npy"), npy).expect("npy");
    let o = depthmine(&[
        "view",
        s(&dir.join("annotations/v/000000.npy")),
        "--out",
        s(&dir.join("v.png")),
    ]);
    assert_eq!(code(&o), Some(2), "{}", text(&o));
    assert!(text(&o).contains("000000.npy"), "{}", text(&o));
    std::fs::remove_dir_all(&dir).ok();
}

/// Finding 3: inside a Slurm array job, `mine` without `--shards` mined a third of its inputs.
#[test]
fn an_array_job_environment_alone_does_not_shard() {
    let dir = tmp_dir("silent-shard");
    let inputs: Vec<String> = (0..3)
        .map(|k| s(&dir.join(format!("missing{k}.mp4"))).to_string())
        .collect();
    let out = dir.join("ds");
    let mut args = vec!["mine", "--out", s(&out), "--no-progress"];
    args.extend(inputs.iter().map(String::as_str));
    let o = Command::new(env!("CARGO_BIN_EXE_depthmine"))
        .args(&args)
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .env("SLURM_ARRAY_TASK_ID", "0")
        .output()
        .expect("run");
    assert_eq!(code(&o), Some(3), "{}", text(&o));
    assert!(text(&o).contains("3 inputs mined"), "{}", text(&o));
    std::fs::remove_dir_all(&dir).ok();
}

/// Finding 4: a second writer into the same folder gets exit 2 at once; temporaries that a
/// killed writer left are removed by the next run.
#[test]
fn a_second_writer_is_refused_and_orphaned_temporaries_are_cleaned() {
    let dir = tmp_dir("lock");
    let out = dir.join("ds");
    let held = depthmine_dataset::FolderLock::acquire(&out, "mine").expect("lock");
    let missing = dir.join("missing.mp4");
    for args in [
        vec!["mine", s(&missing), "--out", s(&out), "--no-progress"],
        vec!["merge", s(&dir), "--out", s(&out)],
    ] {
        let o = depthmine(&args);
        assert_eq!(code(&o), Some(2), "{}", text(&o));
        assert!(text(&o).contains("another depthmine process"), "{}", text(&o));
    }
    drop(held);
    std::fs::create_dir_all(out.join("images/v")).expect("dir");
    let orphan = out.join("images/v/.000001.jpg.otherhost-1-00-0.tmp");
    std::fs::write(&orphan, b"half a jpeg").expect("orphan");
    let o = depthmine(&["mine", s(&missing), "--out", s(&out), "--no-progress"]);
    assert_eq!(code(&o), Some(3), "{}", text(&o));
    assert!(!orphan.exists(), "the orphaned temporary is removed");
    assert!(text(&o).contains("removed 1 temporary"), "{}", text(&o));
    std::fs::remove_dir_all(&dir).ok();
}

/// Finding 5: a folder without run.json silently took new options, the version was not
/// compared, one unparsable manifest failed every later run, and `./x` and `/abs/x` were two videos.
#[test]
fn resume_checks_the_run_and_survives_a_bad_manifest() {
    let dir = tmp_dir("resume-identity");
    let out = dir.join("ds");
    let a = dir.join("a.mp4");
    let mine = |extra: &[&str]| {
        let mut args = vec!["mine", s(&a), "--out", s(&out), "--no-progress"];
        args.extend(extra);
        depthmine(&args)
    };
    assert_eq!(code(&mine(&[])), Some(3));
    // No run.json: refused unless forced.
    std::fs::remove_file(out.join("run.json")).expect("rm");
    let o = mine(&[]);
    assert_eq!(code(&o), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--force-resume"), "{}", text(&o));
    // Forced: the run goes on (a.mp4 is done already, so nothing fails in it).
    assert_eq!(code(&mine(&["--force-resume"])), Some(0));
    // Another version: refused unless forced.
    let run = std::fs::read_to_string(out.join("run.json")).expect("run.json");
    let mut info: serde_json::Value = serde_json::from_str(&run).expect("json");
    info["depthmine_version"] = "0.0.1".into();
    std::fs::write(out.join("run.json"), info.to_string()).expect("write");
    let o = mine(&[]);
    assert_eq!(code(&o), Some(2), "{}", text(&o));
    assert!(text(&o).contains("0.0.1"), "{}", text(&o));
    assert_eq!(code(&mine(&["--force-resume"])), Some(0));
    // A garbage manifest of another video is reported, not fatal; a's own bad manifest is redone.
    std::fs::write(out.join("manifests/zzz-00000000.json"), b"{ not json").expect("write");
    let id = depthmine_dataset::Layout::video_id(&a);
    std::fs::write(out.join(format!("manifests/{id}.json")), b"\x00\x01").expect("write");
    let o = mine(&[]);
    assert_eq!(code(&o), Some(3), "{}", text(&o));
    assert!(
        text(&o).contains("redone") && text(&o).contains("zzz-00000000.json"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("1 inputs mined (0 already done)"), "{}", text(&o));
    // The same file under two names is one video.
    let o = Command::new(env!("CARGO_BIN_EXE_depthmine"))
        .current_dir(&dir)
        .args(["mine", "a.mp4", "./a.mp4", s(&a), "--out", s(&out), "--no-progress"])
        .output()
        .expect("run");
    assert!(
        text(&o).contains("1 already done") && text(&o).contains("duplicate"),
        "{}",
        text(&o)
    );
    std::fs::remove_dir_all(&dir).ok();
}
