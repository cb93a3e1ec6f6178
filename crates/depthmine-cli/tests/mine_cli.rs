//! `depthmine mine`, `merge`, `view` end to end: synthetic videos with known depth, the real
//! clips of shared/data, resume after SIGKILL, shards + merge, bad inputs, the numpy format.

mod common;
use common::{colmap_camera, depthmine, ok, s, spawn_quiet, tmp_dir};

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use depthmine_groundtruth::{RgbdSequence, TumSequence};

fn have_ffmpeg() -> bool {
    let found = Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        eprintln!("skipped: the ffmpeg CLI is not installed (scripts/install-deps.sh installs it)");
    }
    found
}

/// A synthetic RGB-D sequence and its frames encoded as H.264 by the ffmpeg CLI.
fn synth_video(dir: &Path, name: &str, seed: u64, scenario: &str, frames: usize) -> (PathBuf, PathBuf) {
    let seq = dir.join(format!("{name}-seq"));
    ok(&depthmine(&[
        "synth",
        "--out",
        s(&seq),
        "--seed",
        &seed.to_string(),
        "--frames",
        &frames.to_string(),
        "--scenario",
        scenario,
    ]));
    let video = dir.join(format!("{name}.mp4"));
    // The same clip on every machine and run: swscale's SIMD RGB→YUV conversion rounds
    // differently per CPU (hence the bit-exact flags), and multi-threaded x264 output depends on
    // thread timing (a loaded machine encoded other bytes), hence one encoder thread.
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-framerate", "25", "-i"])
        .arg(seq.join("rgb").join("%04d.png"))
        .args(["-c:v", "libx264", "-crf", "16", "-pix_fmt", "yuv420p", "-threads", "1"])
        .args(["-sws_flags", "bitexact+accurate_rnd+full_chroma_int"])
        .arg(&video)
        .output()
        .expect("ffmpeg");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    (seq, video)
}

fn read_npy(path: &Path) -> (usize, Vec<f32>) {
    let a = depthmine_dataset::read_npy_f32(path).expect("annotation");
    assert_eq!(a.shape.len(), 2);
    assert_eq!(a.shape[0], 5, "{}", path.display());
    (a.shape[1], a.data)
}

fn records(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("records.jsonl"))
        .expect("records.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json line"))
        .collect()
}

/// Every manifest of a dataset folder.
fn manifests_of(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_dir(out.join("manifests"))
        .expect("manifests")
        .map(|e| serde_json::from_str(&std::fs::read_to_string(e.expect("entry").path()).expect("read")).expect("json"))
        .collect()
}

/// The numbers of a JSON array (`key` names it in the panic message).
fn f64s(v: &serde_json::Value, key: &str) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("{key}"))
        .iter()
        .filter_map(|v| v.as_f64())
        .collect()
}

/// (agreeing pairs, compared pairs) of a dataset against the synthetic GT depth of `seqs`
/// (video file name → its sequence).
fn gt_agreement(out: &Path, seqs: &[(&str, &Path)]) -> (usize, usize) {
    let (mut agree, mut total) = (0, 0);
    for r in records(out) {
        let video = r["video"].as_str().expect("video");
        let Some((_, seq)) = seqs.iter().find(|(n, _)| video.ends_with(n)) else {
            continue;
        };
        let seq = TumSequence::open(seq, None).expect("sequence");
        let ids = seq.frame_ids();
        let frame = seq
            .load(ids[r["frame"].as_u64().expect("frame") as usize])
            .expect("frame");
        let (w, h) = (frame.depth.width as f32, frame.depth.height as f32);
        let (n, d) = read_npy(&out.join(r["annotation_path"].as_str().expect("path")));
        for k in 0..n {
            let at = |row: usize| d[row * n + k];
            let za = frame
                .depth
                .at_nearest(f64::from(at(1) * w - 0.5), f64::from(at(0) * h - 0.5));
            let zb = frame
                .depth
                .at_nearest(f64::from(at(3) * w - 0.5), f64::from(at(2) * h - 0.5));
            if !(za > 0.0 && zb > 0.0) || za == zb {
                continue;
            }
            total += 1;
            agree += usize::from((za > zb) == (at(4) > 0.0));
        }
    }
    (agree, total)
}

#[test]
fn synthetic_videos_give_pairs_that_agree_with_gt_depth() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tmp_dir("gt");
    // Easy scenes and the failure modes QANet must catch (moving objects, repetitive and weak
    // texture, tiny baselines).
    let clips: Vec<(String, PathBuf, PathBuf)> = [
        (21u64, "general"),
        (22, "forward"),
        (23, "moving_objects"),
        (51, "large_moving_object"),
        (52, "repetitive_texture"),
        (51, "low_texture"),
        (52, "tiny_baseline"),
    ]
    .iter()
    .map(|(seed, scenario)| {
        let name = scenario.to_string();
        let (seq, video) = synth_video(&dir, &name, *seed, scenario, 60);
        (format!("{name}.mp4"), seq, video)
    })
    .collect();
    let videos: Vec<&str> = clips.iter().map(|(_, _, v)| s(v)).collect();
    let seqs: Vec<(&str, &Path)> = clips.iter().map(|(n, q, _)| (n.as_str(), q.as_path())).collect();
    let filtered = dir.join("yt");
    let unfiltered = dir.join("yt_uf");
    let mut args = vec!["mine", "--out", s(&filtered), "--no-progress"];
    args.extend(&videos);
    ok(&depthmine(&args));
    let mut args = vec!["mine", "--out", s(&unfiltered), "--no-progress", "--no-filter"];
    args.extend(&videos);
    ok(&depthmine(&args));
    let (a, n) = gt_agreement(&filtered, &seqs);
    let (ua, un) = gt_agreement(&unfiltered, &seqs);
    let (share, ushare) = (a as f64 / n.max(1) as f64, ua as f64 / un.max(1) as f64);
    // Per clip, so a change's figures show which failure mode moved.
    for one in &seqs {
        let (a, n) = gt_agreement(&filtered, std::slice::from_ref(one));
        let (ua, un) = gt_agreement(&unfiltered, std::slice::from_ref(one));
        let pct = |a: usize, n: usize| 100.0 * a as f64 / n.max(1) as f64;
        println!(
            "  {:<24} filtered {a:>5}/{n:<5} = {:6.2} %   unfiltered {ua:>5}/{un:<5} = {:6.2} %",
            one.0,
            pct(a, n),
            pct(ua, un)
        );
    }
    println!(
        "QANet-filtered: {a}/{n} = {:.2} % agree with GT; unfiltered: {ua}/{un} = {:.2} %",
        100.0 * share,
        100.0 * ushare
    );
    assert!(n >= 300, "too few pairs to judge ({n})");
    assert!(share >= 0.95, "filtered agreement {share}");
    assert!(
        ushare + 0.03 < share,
        "the filter must help clearly: {ushare} vs {share}"
    );
    assert!(un > n, "unfiltered keeps more pairs");
}

#[test]
fn real_clips_mine_into_a_valid_dataset() {
    let Some(data) = depthmine_groundtruth::locate_shared_data(Path::new(env!("CARGO_MANIFEST_DIR"))) else {
        eprintln!("skipped: shared/data not found");
        return;
    };
    let dir = tmp_dir("real");
    let out = dir.join("ds");
    let v = |n: &str| data.join("video").join(n);
    let (bikes, tree, carphone) = (v("bikes.mp4"), v("tree.avi"), v("carphone_pristine.mp4"));
    let text = ok(&depthmine(&[
        "mine",
        s(&bikes),
        s(&tree),
        s(&carphone),
        "--out",
        s(&out),
        "--no-progress",
    ]));
    println!("{text}");
    let manifests = manifests_of(&out);
    assert_eq!(manifests.len(), 3);
    for m in &manifests {
        assert_eq!(m["status"], "done", "{m}");
        assert!(
            m["stats"]["pairs_planned"].as_u64().expect("pairs") > 0,
            "{}",
            m["input"]
        );
    }
    let bikes_m = manifests
        .iter()
        .find(|m| m["input"].as_str().is_some_and(|i| i.ends_with("bikes.mp4")))
        .expect("bikes");
    let starts: Vec<u64> = bikes_m["stats"]["shots"]
        .as_array()
        .expect("shots")
        .iter()
        .map(|s| s["start"].as_u64().expect("start"))
        .collect();
    assert_eq!(starts, vec![0, 30, 76, 137, 187, 242]);
    // tree.avi's handheld camera barely moves: the pre-screen drops its pairs before SIFT,
    // each listed with the flow it measured (below the default 3 px, on enough tracks).
    let tree_m = manifests
        .iter()
        .find(|m| m["input"].as_str().is_some_and(|i| i.ends_with("tree.avi")))
        .expect("tree");
    let screened = tree_m["stats"]["screened_out"].as_array().expect("screened_out");
    assert!(!screened.is_empty(), "{tree_m}");
    assert_eq!(
        tree_m["stats"]["rejections"]["little_motion"].as_u64(),
        Some(screened.len() as u64)
    );
    for p in screened {
        let (flow, tracks) = (
            p["flow_px"].as_f64().expect("flow"),
            p["tracks"].as_u64().expect("tracks"),
        );
        assert!(flow < 3.0 && tracks >= 8, "{p}");
    }
    check_dataset_with_numpy(&out);
    check_exports(&out, &dir);
    assert!(out.join("report.html").is_file());
    let report = std::fs::read_to_string(out.join("report.html")).expect("report");
    assert!(
        report.contains("τ = 5.610") && report.contains("<svg"),
        "histogram with τ and a gallery"
    );
    assert!(report.contains("pre-screen before SIFT"), "the screen's stage time");
    // Gallery entries show the dataset's own images (no thumbnails written) with their pairs
    // drawn over them: every href is a written image, and each entry has its points.
    let hrefs: Vec<&str> = report
        .split("<image href=\"")
        .skip(1)
        .map(|rest| &rest[..rest.find('"').expect("closing quote")])
        .collect();
    assert!(!hrefs.is_empty(), "a gallery entry");
    for href in &hrefs {
        assert!(href.starts_with("images/") && out.join(href).is_file(), "{href}");
    }
    assert!(
        report.matches("<circle ").count() >= 2 * hrefs.len(),
        "each gallery image has its pairs' points"
    );
    assert!(
        !std::fs::read_dir(out.join("report")).expect("report/").any(|e| e
            .expect("entry")
            .path()
            .extension()
            .is_some_and(|x| x == "jpg")),
        "no thumbnails"
    );
    // bikes.mp4 has reconstructions sharing a frame: their agreement is in the report and the
    // summary, split at τ.
    assert!(report.contains("Cross-reconstruction agreement (no GT)") && report.contains("score &lt; τ"));
    assert!(text.contains("cross-reconstruction agreement (no GT)"), "{text}");
    // `view` draws one image's pairs.
    let first = std::fs::read_to_string(out.join("index.csv")).expect("index");
    let image = first
        .lines()
        .next()
        .expect("an image")
        .split(',')
        .next()
        .expect("path")
        .to_string();
    let png = dir.join("view.png");
    ok(&depthmine(&["view", s(&out.join(&image)), "--out", s(&png)]));
    assert!(image::open(&png).is_ok());
}

/// Loads `index.csv` and every annotation with numpy and checks shapes, ranges and relations.
fn check_dataset_with_numpy(out: &Path) {
    let script = r#"
import csv, os, sys
import numpy as np
root = sys.argv[1]
rows = list(csv.reader(open(os.path.join(root, "index.csv"))))
assert rows, "empty index"
for image, annotation in rows:
    assert os.path.isfile(os.path.join(root, image)), image
    a = np.load(os.path.join(root, annotation))
    assert a.dtype == np.float32 and a.ndim == 2 and a.shape[0] == 5 and a.shape[1] >= 10, (annotation, a.shape)
    assert np.all((a[:4] >= 0) & (a[:4] <= 1)), annotation
    assert set(np.unique(a[4]).tolist()) <= {-1.0, 1.0}, annotation
    assert np.any(a[0] != a[2]) or np.any(a[1] != a[3]), annotation
print(len(rows), "images ok")
"#;
    run_with_numpy("numpy", script, &[s(out)]);
}

/// Runs a Python script with arguments under the first python3 that has NumPy (the test fails
/// if the script does); skips with a message where none has it.
fn run_with_numpy(label: &str, script: &str, args: &[&str]) {
    for python in ["python3", "/usr/bin/python3"] {
        let has_numpy = Command::new(python)
            .args(["-c", "import numpy"])
            .output()
            .is_ok_and(|o| o.status.success());
        if has_numpy {
            let o = Command::new(python)
                .args(["-c", script])
                .args(args)
                .output()
                .expect("python");
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            println!("{label}: {}", String::from_utf8_lossy(&o.stdout).trim());
            return;
        }
    }
    eprintln!("skipped the {label} check: no python3 with numpy (scripts/install-deps.sh installs python3-numpy)");
}

/// `depthmine export`: the release's pickles read back with `pickle.load` equal the `.npy`
/// arrays, and the WebDataset shards hold every image once with its own annotation bytes.
fn check_exports(out: &Path, dir: &Path) {
    let (pkl, wds) = (dir.join("pkl"), dir.join("wds"));
    ok(&depthmine(&["export", s(out), "--youtube3d-pkl", s(&pkl)]));
    ok(&depthmine(&[
        "export",
        s(out),
        "--webdataset",
        s(&wds),
        "--samples-per-shard",
        "7",
    ]));
    // Exporting into a folder that already holds an export is refused (exit 2, named).
    let again = depthmine(&["export", s(out), "--webdataset", s(&wds)]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("not empty"));
    let script = r#"
import csv, io, os, pickle, sys, tarfile
import numpy as np
root, pkl, wds = sys.argv[1:4]
rows = list(csv.reader(open(os.path.join(root, "index.csv"))))
prows = list(csv.reader(open(os.path.join(pkl, "index.csv"))))
assert len(rows) == len(prows)
for (image, annotation), (pimage, pannotation) in zip(rows, prows):
    assert image == pimage and pannotation.endswith(".pkl")
    a = np.load(os.path.join(root, annotation))
    with open(os.path.join(pkl, pannotation), "rb") as f:
        b = pickle.load(f)
    assert b.dtype == a.dtype and np.array_equal(a, b), pannotation
    assert open(os.path.join(pkl, pimage), "rb").read() == open(os.path.join(root, image), "rb").read()
seen = {}
for shard in sorted(os.listdir(wds)):
    with tarfile.open(os.path.join(wds, shard)) as t:
        for m in t.getmembers():
            key, ext = m.name.rsplit(".", 1)
            seen.setdefault(key, {})[ext] = t.extractfile(m).read()
assert len(seen) == len(rows), (len(seen), len(rows))
for image, annotation in rows:
    key = image[len("images/"):].rsplit(".", 1)[0]
    s = seen[key]
    assert s["npy"] == open(os.path.join(root, annotation), "rb").read(), key
    assert s["jpg"] == open(os.path.join(root, image), "rb").read(), key
    assert np.array_equal(np.load(io.BytesIO(s["npy"])), np.load(os.path.join(root, annotation)))
print(len(rows), "pickles and", len(seen), "webdataset samples ok")
"#;
    run_with_numpy("exports", script, &[s(out), s(&pkl), s(&wds)]);
}

/// Every image of a `--keep-reconstructions` dataset has its COLMAP model, with the record's
/// focal length, the frame among its two images, and at least one point.
fn check_kept_models(out: &Path) {
    let records = records(out);
    assert!(!records.is_empty());
    for r in &records {
        let (video, frame) = (r["video_id"].as_str().expect("id"), r["frame"].as_u64().expect("frame"));
        let model = out.join("reconstructions").join(video).join(format!("{frame:06}"));
        let camera = colmap_camera(&model);
        assert_eq!(camera[4].parse::<f64>().expect("f"), r["focal_px"].as_f64().expect("f"));
        let images = std::fs::read_to_string(model.join("images.txt")).expect("images.txt");
        assert!(images.contains(&format!(" {frame:06}.jpg\n")), "{images}");
        let paired = r["paired_frame"].as_u64().expect("paired");
        assert!(images.contains(&format!(" {paired:06}.jpg\n")), "{images}");
        let points = std::fs::read_to_string(model.join("points3D.txt")).expect("points3D.txt");
        let n = points.lines().filter(|l| !l.starts_with('#')).count();
        assert!(n >= 1 && n <= r["num_inliers"].as_u64().expect("n") as usize);
    }
}

/// Four short synthetic clips for resume and shard tests.
fn small_clips(dir: &Path) -> Vec<PathBuf> {
    [(31u64, "general"), (32, "forward"), (33, "sideways"), (34, "general")]
        .iter()
        .enumerate()
        .map(|(k, (seed, scenario))| synth_video(dir, &format!("clip{k}"), *seed, scenario, 40).1)
        .collect()
}

fn annotations(out: &Path) -> Vec<(String, Vec<u8>)> {
    std::fs::read_to_string(out.join("index.csv"))
        .expect("index")
        .lines()
        .map(|l| {
            let ann = l.split(',').nth(1).expect("annotation column").to_string();
            let bytes = std::fs::read(out.join(&ann)).expect("annotation file");
            (ann, bytes)
        })
        .collect()
}

#[test]
fn a_killed_run_resumes_to_the_same_dataset() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tmp_dir("resume");
    let clips = small_clips(&dir);
    let clip_args: Vec<&str> = clips.iter().map(|p| s(p)).collect();
    let whole = dir.join("whole");
    let mut args = vec!["mine", "--out", s(&whole), "--no-progress", "--seed", "5"];
    args.extend(&clip_args);
    ok(&depthmine(&args));

    let resumed = dir.join("resumed");
    let mut args = vec![
        "mine",
        "--out",
        s(&resumed),
        "--no-progress",
        "--seed",
        "5",
        "--jobs",
        "1",
    ];
    args.extend(&clip_args);
    let mut child = spawn_quiet(&args);
    // Kill it once the first video is done and before the last.
    let start = Instant::now();
    // Finished manifests only (an atomic write's temporary file starts with a dot).
    let manifests = |d: &Path| {
        std::fs::read_dir(d.join("manifests"))
            .map(|r| {
                r.filter_map(|e| e.ok())
                    .filter(|e| {
                        let name = e.file_name().to_string_lossy().into_owned();
                        name.ends_with(".json") && !name.starts_with('.')
                    })
                    .count()
            })
            .unwrap_or(0)
    };
    while manifests(&resumed) == 0 && start.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().expect("SIGKILL");
    child.wait().ok();
    let done = manifests(&resumed);
    assert!(
        (1..clips.len()).contains(&done),
        "killed after {done} of {} videos",
        clips.len()
    );
    let text = ok(&depthmine(&args));
    assert!(text.contains(&format!("({done} already done)")), "{text}");
    assert_eq!(
        std::fs::read_to_string(whole.join("index.csv")).expect("index"),
        std::fs::read_to_string(resumed.join("index.csv")).expect("index")
    );
    assert_eq!(annotations(&whole), annotations(&resumed));
    assert!(!annotations(&whole).is_empty());

    // Shards 0/3, 1/3, 2/3 then merge: the same dataset as one run (with COLMAP models kept,
    // which changes nothing else).
    let mut shard_dirs = Vec::new();
    for i in 0..3 {
        let d = dir.join(format!("shard{i}"));
        let shard = format!("{i}/3");
        let mut args = vec![
            "mine",
            "--out",
            s(&d),
            "--no-progress",
            "--seed",
            "5",
            "--shard",
            &shard,
            "--keep-reconstructions",
        ];
        args.extend(&clip_args);
        ok(&depthmine(&args));
        shard_dirs.push(d);
    }
    let merged = dir.join("merged");
    let mut args = vec!["merge", "--out", s(&merged)];
    args.extend(shard_dirs.iter().map(|d| s(d)));
    ok(&depthmine(&args));
    assert_eq!(
        std::fs::read_to_string(whole.join("index.csv")).expect("index"),
        std::fs::read_to_string(merged.join("index.csv")).expect("index")
    );
    assert_eq!(annotations(&whole), annotations(&merged));
    check_kept_models(&merged);
    // The array-job environment gives the same shard as the flag.
    let env_dir = dir.join("env-shard");
    let mut args = vec![
        "mine",
        "--out",
        s(&env_dir),
        "--no-progress",
        "--seed",
        "5",
        "--shards",
        "3",
    ];
    args.extend(&clip_args);
    let o = Command::new(env!("CARGO_BIN_EXE_depthmine"))
        .args(&args)
        .env("JOB_COMPLETION_INDEX", "1")
        .output()
        .expect("run");
    ok(&o);
    assert_eq!(
        std::fs::read_to_string(env_dir.join("index.csv")).expect("index"),
        std::fs::read_to_string(shard_dirs[1].join("index.csv")).expect("index")
    );
    // Resuming with other options is refused, not mixed in.
    let mut args = vec!["mine", "--out", s(&whole), "--no-progress", "--seed", "6"];
    args.extend(&clip_args);
    let o = depthmine(&args);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn bad_inputs_are_reported_and_the_batch_goes_on() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tmp_dir("bad");
    let (_, good) = synth_video(&dir, "good", 41, "general", 40);
    let zero = dir.join("zero.mp4");
    std::fs::write(&zero, b"").expect("write");
    let text = dir.join("text.mp4");
    std::fs::write(&text, "not a video at all\n".repeat(100)).expect("write");
    let truncated = dir.join("truncated.mp4");
    let bytes = std::fs::read(&good).expect("read");
    std::fs::write(&truncated, &bytes[..bytes.len() / 4]).expect("write");
    let missing = dir.join("missing.mp4");
    let one_frame = dir.join("one_frame.mp4");
    let still = dir.join("still.mp4");
    for (out, filter) in [
        (&one_frame, "testsrc=size=320x240:rate=25:duration=0.04"),
        (&still, "color=c=gray:size=320x240:rate=25:duration=2"),
    ] {
        let o = Command::new("ffmpeg")
            .args([
                "-v", "error", "-y", "-f", "lavfi", "-i", filter, "-c:v", "libx264", "-pix_fmt", "yuv420p",
            ])
            .arg(out)
            .output()
            .expect("ffmpeg");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let out = dir.join("ds");
    let o = depthmine(&[
        "mine",
        s(&zero),
        s(&text),
        s(&truncated),
        s(&missing),
        s(&one_frame),
        s(&still),
        s(&good),
        "--out",
        s(&out),
        "--no-progress",
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "some inputs failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let failures: Vec<serde_json::Value> = std::fs::read_to_string(out.join("failures.jsonl"))
        .expect("failures")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    let failed: Vec<&str> = failures.iter().map(|f| f["input"].as_str().expect("input")).collect();
    for bad in [&zero, &text, &missing, &one_frame] {
        assert!(
            failed.contains(&s(bad)),
            "{} not in failures: {failed:?}",
            bad.display()
        );
        let f = failures.iter().find(|f| f["input"] == s(bad)).expect("failure");
        assert!(!f["reason"].as_str().expect("reason").is_empty());
    }
    // A truncated file either fails or yields what was decodable; a still video yields no pair, with a reason.
    let manifest = |p: &Path| -> serde_json::Value {
        let id = depthmine_dataset::Layout::video_id(p);
        serde_json::from_str(
            &std::fs::read_to_string(out.join("manifests").join(format!("{id}.json"))).expect("manifest"),
        )
        .expect("json")
    };
    let still_m = manifest(&still);
    assert_eq!(still_m["stats"]["images"], 0);
    assert!(still_m["reason"].as_str().is_some_and(|r| !r.is_empty()), "{still_m}");
    let t = manifest(&truncated);
    assert!(
        t["status"] == "failed" || t["stats"]["frames_decoded"].as_u64().expect("frames") < 40,
        "{t}"
    );
    // The good video went through.
    assert!(manifest(&good)["stats"]["images"].as_u64().expect("images") > 0);
    check_dataset_with_numpy(&out);
}

/// A record of `pair` whose depths are the GT depth at a pixel grid (x2 = x1: the cue values are
/// meaningless, the depth order is exact), to check that external records pass through the
/// same sampler untouched.
fn gt_record(seq: &TumSequence, sequence: &str, pair: [u32; 2], size: (u32, u32), step: usize) -> serde_json::Value {
    let ids = seq.frame_ids();
    let (a, b) = (
        seq.load(ids[pair[0] as usize]).expect("frame"),
        seq.load(ids[pair[1] as usize]).expect("frame"),
    );
    let mut points = Vec::new();
    for y in (4..a.depth.height).step_by(step) {
        for x in (4..a.depth.width).step_by(step) {
            let (za, zb) = (
                a.depth.at_nearest(x as f64, y as f64),
                b.depth.at_nearest(x as f64, y as f64),
            );
            if za > 0.0 && zb > 0.0 {
                points.push(depthmine_dataset::PointRecord {
                    x1: x as f64,
                    y1: y as f64,
                    x2: x as f64,
                    y2: y as f64,
                    depth1: Some(f64::from(za)),
                    depth2: Some(f64::from(zb)),
                    sampson_px: 0.1,
                    tri_angle_deg: 10.0,
                });
            }
        }
    }
    serde_json::to_value(depthmine_dataset::ReconstructionRecord {
        sequence: sequence.into(),
        frames: pair,
        width: size.0,
        height: size.1,
        focal_px: 500.0,
        focal_observable: true,
        mean_reproj_error_px: 0.1,
        num_matches: points.len(),
        points,
        gt_quality: None,
        scenario: None,
        timings_ms: Default::default(),
    })
    .expect("record json")
}

#[test]
fn external_reconstructions_go_through_the_same_sampler() {
    let dir = tmp_dir("external");
    let seq_dir = dir.join("walk");
    ok(&depthmine(&[
        "synth",
        "--out",
        s(&seq_dir),
        "--seed",
        "61",
        "--frames",
        "40",
        "--scenario",
        "general",
    ]));
    // The plan does not depend on the reconstructions: an own run shows which pairs it has.
    // Stride 4: pairs share frames, so a frame has several records to choose from.
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "mine",
            s(&seq_dir),
            "--out",
            s(out),
            "--no-progress",
            "--frame-stride",
            "4",
        ];
        args.extend(extra);
        depthmine(&args)
    };
    let own = dir.join("own");
    ok(&run(&own, &["--no-filter"]));
    let manifest_of = |out: &Path| -> serde_json::Value {
        let id = depthmine_dataset::Layout::video_id(&seq_dir);
        serde_json::from_str(&std::fs::read_to_string(out.join("manifests").join(format!("{id}.json"))).expect("m"))
            .expect("json")
    };
    let m = manifest_of(&own);
    let size = (
        m["stats"]["width"].as_u64().expect("w") as u32,
        m["stats"]["height"].as_u64().expect("h") as u32,
    );
    let pairs: Vec<[u32; 2]> = m["stats"]["pairs"]
        .as_array()
        .expect("pairs")
        .iter()
        .map(|p| {
            [
                p["first"].as_u64().expect("f") as u32,
                p["second"].as_u64().expect("s") as u32,
            ]
        })
        .collect();
    assert!(pairs.len() >= 4, "{pairs:?}");
    let seq = TumSequence::open(&seq_dir, None).expect("sequence");
    // The first pair is left out, the second has the wrong size, the rest are GT with point
    // grids of different densities (so --no-filter's choice by most points is visible).
    let mut lines = Vec::new();
    lines.push(gt_record(&seq, "walk", pairs[1], (size.0 + 1, size.1), 9).to_string());
    let mut points_of = std::collections::HashMap::new();
    for (k, &p) in pairs[2..].iter().enumerate() {
        let record = gt_record(&seq, "walk", p, size, 7 + 3 * (k % 3));
        points_of.insert(p, record["points"].as_array().expect("points").len());
        lines.push(record.to_string());
    }
    let file = dir.join("colmap.jsonl");
    std::fs::write(&file, lines.join("\n") + "\n").expect("write");
    let ext = dir.join("ext");
    let from_file = ["--no-filter", "--reconstructions", s(&file)];
    ok(&run(&ext, &from_file));
    let m = manifest_of(&ext);
    let st = &m["stats"];
    assert_eq!(st["frames_with_features"], 0, "no SIFT with external records");
    assert_eq!(st["rejections"]["not_in_records"], 1, "{st}");
    assert_eq!(st["rejections"]["records_size_mismatch"], 1, "{st}");
    assert_eq!(st["reconstructions"].as_u64(), Some(pairs.len() as u64 - 2));
    let (agree, total) = gt_agreement(&ext, &[("walk", seq_dir.as_path())]);
    assert!(total >= 300, "{total} pairs");
    assert_eq!(agree, total, "GT records must give GT-consistent pairs");
    // Each image comes from the record with the most points among those containing its frame.
    let mut contested = 0;
    for r in records(&ext) {
        let frame = r["frame"].as_u64().expect("frame") as u32;
        let counts: Vec<usize> = points_of
            .iter()
            .filter(|(p, _)| p.contains(&frame))
            .map(|(_, &n)| n)
            .collect();
        let most = counts.iter().copied().max().expect("a record has this frame");
        contested += usize::from(counts.iter().any(|&n| n != most));
        assert_eq!(r["num_inliers"].as_u64(), Some(most as u64), "frame {frame}: {r}");
    }
    assert!(contested >= 2, "too few frames with a choice to make ({contested})");

    // A folder mined from these records refuses other records; a bad file is named.
    std::fs::write(&file, lines[1..].join("\n") + "\n").expect("write");
    let o = run(&ext, &from_file);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::write(&file, "{\"sequence\": \"walk\"}\n").expect("write");
    let o = run(&dir.join("x"), &["--reconstructions", s(&file)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("colmap.jsonl") && err.contains("line 1"), "{err}");
}

/// Issue #12, finding 4: a second `mine` into a folder another `mine` is writing used to delete
/// that run's images in progress. Now it exits 2 at once, and the first run's dataset is whole.
#[test]
fn a_concurrent_second_run_is_refused_and_the_first_stays_whole() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tmp_dir("concurrent");
    let clips = small_clips(&dir);
    let out = dir.join("ds");
    let mut args = vec!["mine", "--out", s(&out), "--no-progress", "--jobs", "1"];
    args.extend(clips.iter().map(|p| s(p)));
    let mut first = spawn_quiet(&args);
    let start = Instant::now();
    while !out.join("run.json").is_file() && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let t = Instant::now();
    let second = depthmine(&args);
    let waited = t.elapsed();
    let still_running = first.try_wait().expect("poll").is_none();
    assert_eq!(
        second.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&second.stderr)
    );
    assert!(
        String::from_utf8_lossy(&second.stderr).contains("another depthmine process"),
        "{}",
        String::from_utf8_lossy(&second.stderr)
    );
    assert!(
        still_running,
        "the first run must still be going for this test to mean anything"
    );
    assert!(
        waited < Duration::from_secs(10),
        "refused at once, not after waiting ({waited:?})"
    );
    assert!(first.wait().expect("wait").success());
    let index = std::fs::read_to_string(out.join("index.csv")).expect("index");
    assert!(!index.is_empty());
    for line in index.lines() {
        for rel in line.split(',') {
            assert!(out.join(rel).is_file(), "{rel} listed but missing");
        }
    }
}

/// Everything a run wrote that must not depend on where or how it ran: the index, every image
/// and annotation byte, and the records without their timings.
fn output_fingerprint(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = vec![(
        "index.csv".to_string(),
        std::fs::read(out.join("index.csv")).expect("index"),
    )];
    for mut r in records(out) {
        r.as_object_mut().expect("record").remove("timings_ms");
        let image = r["image_path"].as_str().expect("image path").to_string();
        files.push((format!("record {image}"), r.to_string().into_bytes()));
        files.push((image.clone(), std::fs::read(out.join(&image)).expect("image")));
    }
    files.extend(annotations(out));
    files
}

/// Issue #12, finding 11: the same clips gave other bytes on another CPU dispatch level
/// (OpenCV's SIFT picks AVX2 or SSE kernels at run time; swscale's SIMD colour conversion
/// rounds differently; QANet scores depended on their batch). Mined with OpenCV's dispatched
/// kernels disabled, with glibc's FMA/AVX2 maths disabled, with libjpeg-turbo's SIMD disabled,
/// and with 1 or 2 worker threads, the output must be byte-identical.
#[test]
fn mining_output_does_not_depend_on_cpu_dispatch_or_threads() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tmp_dir("determinism");
    // The low-texture clip is the one whose scores flipped between runs.
    let clips: Vec<PathBuf> = [(51u64, "low_texture"), (21, "general")]
        .iter()
        .map(|(seed, scenario)| synth_video(&dir, scenario, *seed, scenario, 60).1)
        .collect();
    let run = |name: &str, jobs: &str, env: &[(&str, &str)]| {
        let out = dir.join(name);
        let mut args = vec!["mine", "--out", s(&out), "--no-progress", "--no-filter", "--jobs", jobs];
        args.extend(clips.iter().map(|p| s(p)));
        let mut command = Command::new(env!("CARGO_BIN_EXE_depthmine"));
        command.args(&args);
        for (k, v) in env {
            command.env(k, v);
        }
        ok(&command.output().expect("run"));
        output_fingerprint(&out)
    };
    let reference = run("jobs2", "2", &[]);
    assert!(reference.len() > 10, "too little output to compare");
    for (name, jobs, env) in [
        ("jobs1", "1", vec![]),
        ("no-avx", "2", vec![("OPENCV_CPU_DISABLE", "AVX2,FMA3,AVX")]),
        (
            "glibc-no-fma",
            "2",
            vec![("GLIBC_TUNABLES", "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F")],
        ),
        // libjpeg-turbo's JPEG encoder without its SIMD kernels.
        ("jpeg-no-simd", "2", vec![("JSIMD_FORCENONE", "1")]),
    ] {
        let other = run(name, jobs, &env);
        assert_eq!(other.len(), reference.len(), "{name}: another number of files");
        for (a, b) in reference.iter().zip(&other) {
            assert!(a == b, "{name}: {} differs from {}", b.0, a.0);
        }
    }
}

#[test]
fn a_relative_rule_keeps_a_share_of_every_shot_and_says_so() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tmp_dir("top-fraction");
    let (_, clip) = synth_video(&dir, "top", 41, "general", 60);
    let out = dir.join("top");
    ok(&depthmine(&[
        "mine",
        s(&clip),
        "--out",
        s(&out),
        "--keep-top-fraction",
        "0.5",
        "--rank-per",
        "shot",
        "--no-progress",
    ]));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).expect("run.json")).expect("json");
    assert!(run["threshold"].is_null(), "no τ unless asked: {run}");
    let manifests = manifests_of(&out);
    let stats = &manifests[0]["stats"];
    let (scores, cutoffs) = (
        f64s(&stats["scores"], "scores"),
        f64s(&stats["relative_cutoffs"], "relative_cutoffs"),
    );
    assert_eq!(cutoffs.len(), scores.len());
    let kept = scores.iter().zip(&cutoffs).filter(|(s, c)| s >= c).count();
    assert_eq!(stats["kept"].as_u64(), Some(kept as u64));
    assert!(
        2 * kept >= scores.len() && kept < scores.len(),
        "{kept} of {}",
        scores.len()
    );
    for image in manifests[0]["images"].as_array().expect("images") {
        assert!(out.join(image["image_path"].as_str().expect("path")).is_file());
    }
    let report = std::fs::read_to_string(out.join("report.html")).expect("report");
    assert!(report.contains("top fraction"), "the report names the rule");
    // Ranked by score and agreement: the cutoff applies to the recorded keys, not the scores.
    let fused = dir.join("fused");
    ok(&depthmine(&[
        "mine",
        s(&clip),
        "--out",
        s(&fused),
        "--keep-top-fraction",
        "0.5",
        "--rank-by",
        "fused",
        "--no-progress",
    ]));
    let manifest = &manifests_of(&fused)[0];
    let numbers = |key: &str| f64s(&manifest["stats"][key], key);
    let (keys, fused_cutoffs) = (numbers("relative_keys"), numbers("relative_cutoffs"));
    assert_eq!(keys.len(), numbers("scores").len());
    assert!(keys.iter().all(|k| (0.0..=1.0).contains(k)), "{keys:?}");
    let kept = keys.iter().zip(&fused_cutoffs).filter(|(k, c)| k >= c).count();
    assert_eq!(manifest["stats"]["kept"].as_u64(), Some(kept as u64));
    let report = std::fs::read_to_string(fused.join("report.html")).expect("report");
    assert!(report.contains("fused rank"), "the report says what it ranked by");
    assert!(!std::fs::read_to_string(out.join("report.html"))
        .expect("report")
        .contains("fused rank"));
    // A fraction outside (0, 1], --no-filter with it and --rank-by without it are refused.
    let bad_out = dir.join("bad");
    for bad in [
        &["--keep-top-fraction", "1.5"][..],
        &["--keep-top-fraction", "0.3", "--no-filter"],
        &["--rank-by", "fused"],
        &[
            "--keep-top-fraction",
            "0.3",
            "--rank-by",
            "fused",
            "--keep-reconstructions",
        ],
    ] {
        let mut args = vec!["mine", s(&clip), "--out", s(&bad_out), "--no-progress"];
        args.extend_from_slice(bad);
        assert!(!depthmine(&args).status.success(), "{bad:?}");
    }
}

#[test]
fn saved_records_replay_the_mining_and_pseudo_label_qanet() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tmp_dir("save-records");
    let (seq, clip) = synth_video(&dir, "saved", 41, "general", 60);
    let first = dir.join("first");
    ok(&depthmine(&[
        "mine",
        s(&clip),
        "--out",
        s(&first),
        "--no-filter",
        "--save-records",
        "--no-progress",
    ]));
    let folder = first.join("qanet-records");
    let files: Vec<PathBuf> = std::fs::read_dir(&folder)
        .expect("qanet-records/")
        .map(|e| e.expect("entry").path())
        .collect();
    assert_eq!(files.len(), 1, "one file per video, no temporary left: {files:?}");
    let manifest = &manifests_of(&first)[0];
    let lines = std::fs::read_to_string(&files[0]).expect("records");
    let reconstructed = manifest["stats"]["reconstructions"].as_u64().expect("count");
    assert!(reconstructed > 3);
    assert_eq!(
        lines.lines().count() as u64,
        reconstructed,
        "every reconstruction, kept or not"
    );
    // The saved records replayed instead of SIFT and two-view give the same dataset.
    let replay = dir.join("replay");
    ok(&depthmine(&[
        "mine",
        s(&clip),
        "--out",
        s(&replay),
        "--no-filter",
        "--reconstructions",
        s(&files[0]),
        "--no-progress",
    ]));
    let (a, b) = (output_fingerprint(&first), output_fingerprint(&replay));
    assert!(a.len() > 10 && a.len() == b.len(), "{} vs {} files", a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!(x == y, "replay: {} differs from {}", y.0, x.0);
    }
    // They pseudo-label QANet's training (no GT read from them).
    let set = dir.join("set.jsonl");
    ok(&depthmine(&[
        "qanet",
        "build-set",
        "--rgbd",
        s(&seq),
        "--pairs-per-sequence",
        "12",
        "--out",
        s(&set),
        "--no-progress",
    ]));
    let model = dir.join("model.json");
    let out = ok(&depthmine(&[
        "qanet",
        "train",
        "--train",
        s(&set),
        "--pseudo",
        s(&files[0]),
        "--epochs",
        "1",
        "--out",
        s(&model),
        "--no-progress",
    ]));
    assert!(out.contains("pseudo-labelled"), "{out}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&model).expect("model")).expect("json");
    let pseudo = json["training"]["pseudo_records"].as_u64().expect("pseudo_records");
    assert!(pseudo > 0 && pseudo <= reconstructed, "{pseudo} of {reconstructed}");
    // Records that share no frame cannot be pseudo-labelled: a named error, not a silent no-op.
    let lonely = dir.join("lonely.jsonl");
    std::fs::write(&lonely, format!("{}\n", lines.lines().next().expect("a line"))).expect("write");
    let refused = depthmine(&[
        "qanet",
        "train",
        "--train",
        s(&set),
        "--pseudo",
        s(&lonely),
        "--epochs",
        "1",
        "--out",
        s(&dir.join("m2.json")),
        "--no-progress",
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("lonely.jsonl"));
}
