//! `depthmine match` and `depthmine reconstruct` on real images (skipped without shared/data)
//! and on bad input.

mod common;
use common::{colmap_camera, depthmine, json, rotation_of_quaternion, s, tmp_dir};

use std::path::{Path, PathBuf};

fn data_dir() -> Option<PathBuf> {
    let dir = depthmine_groundtruth::locate_shared_data(Path::new(env!("CARGO_MANIFEST_DIR")));
    if dir.is_none() {
        eprintln!("skipping: shared/data not found (set DEPTHMINE_SHARED_DATA)");
    }
    dir
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    let n = |v: [f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    (dot / (n(a) * n(b))).clamp(-1.0, 1.0).acos().to_degrees()
}

fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().expect("array");
    [0, 1, 2].map(|i| a[i].as_f64().expect("number"))
}

#[test]
fn match_is_deterministic_and_feeds_two_view() {
    let Some(data) = data_dir() else { return };
    let dir = tmp_dir("det");
    let (a, b) = (data.join("pairs/basketball1.png"), data.join("pairs/basketball2.png"));
    let (m1, m2) = (dir.join("m1.json"), dir.join("m2.json"));
    for out in [&m1, &m2] {
        let o = depthmine(&["match", s(&a), s(&b), "--out", s(out)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (bytes1, bytes2) = (std::fs::read(&m1).expect("m1"), std::fs::read(&m2).expect("m2"));
    assert_eq!(
        bytes1, bytes2,
        "same images and options must give byte-identical matches files"
    );
    let v: serde_json::Value = serde_json::from_slice(&bytes1).expect("json");
    assert!(v["matches"].as_array().expect("matches").len() > 50);
    let o = depthmine(&["two-view", "--matches", s(&m1), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn motorcycle_reconstructs_as_a_rectified_pair() {
    let Some(data) = data_dir() else { return };
    let dir = tmp_dir("moto");
    let viz = dir.join("viz.png");
    let m = data.join("stereo/motorcycle");
    let v = json(&depthmine(&[
        "reconstruct",
        s(&m.join("im0.png")),
        s(&m.join("im1.png")),
        "--json",
        "--viz",
        s(&viz),
    ]));
    assert_eq!(v["status"], "ok");
    let t = vec3(&v["cam2_from_cam1"]["translation"]);
    let err = angle_deg(t, [-1.0, 0.0, 0.0]);
    eprintln!(
        "motorcycle: translation {t:?}, {err:.3}° from −x, {} matches",
        v["num_matches"]
    );
    assert!(err < 2.0, "translation {err}° from the x axis");
    assert_eq!(v["focal_observable"], false);
    assert!(v["num_keypoints"][0].as_u64().expect("n") > 500);
    let img = image::open(&viz).expect("viz is an image");
    assert_eq!((img.width(), img.height()), (2 * 741, 500));
    std::fs::remove_dir_all(&dir).ok();
}

/// `reconstruct --colmap --ply`: the COLMAP model holds the JSON's pose (qvec of R), focal and
/// point count, and the PLY one vertex per point (pycolmap reads the model back in the Python
/// suite, python/tests/test_exports.py).
#[test]
fn reconstruct_exports_a_colmap_model_and_a_ply() {
    let Some(data) = data_dir() else { return };
    let dir = tmp_dir("colmap");
    let (model, ply) = (dir.join("model"), dir.join("points.ply"));
    let (a, b) = (data.join("pairs/rubberwhale1.png"), data.join("pairs/rubberwhale2.png"));
    let v = json(&depthmine(&[
        "reconstruct",
        s(&a),
        s(&b),
        "--json",
        "--colmap",
        s(&model),
        "--ply",
        s(&ply),
    ]));
    assert_eq!(v["status"], "ok");
    let n = v["num_in_front"].as_u64().expect("n") as usize;
    let camera = colmap_camera(&model);
    assert_eq!(camera[1], "SIMPLE_PINHOLE");
    assert_eq!(camera[4].parse::<f64>().expect("f"), v["focal_px"].as_f64().expect("f"));
    let images = std::fs::read_to_string(model.join("images.txt")).expect("images");
    let lines: Vec<&str> = images.lines().filter(|l| !l.starts_with('#')).collect();
    let q: Vec<f64> = lines[2]
        .split(' ')
        .skip(1)
        .take(4)
        .map(|x| x.parse().expect("q"))
        .collect();
    // R from the unit quaternion (Hamilton, w first), against the JSON's rotation.
    let r = rotation_of_quaternion(q[0], q[1], q[2], q[3]);
    for (i, row) in r.iter().enumerate() {
        for (j, value) in row.iter().enumerate() {
            let want = v["cam2_from_cam1"]["rotation"][i][j].as_f64().expect("r");
            assert!((value - want).abs() < 1e-12, "R[{i}][{j}] {value} vs {want}");
        }
    }
    assert_eq!(lines[3].split(' ').count(), 3 * n);
    let points = std::fs::read_to_string(model.join("points3D.txt")).expect("points");
    assert_eq!(points.lines().filter(|l| !l.starts_with('#')).count(), n);
    let bytes = std::fs::read(&ply).expect("ply");
    let header = String::from_utf8_lossy(&bytes[..300.min(bytes.len())]);
    assert!(header.contains(&format!("element vertex {n}\n")), "{header}");
    let body = bytes.len() - (header.find("end_header\n").expect("end") + "end_header\n".len());
    assert_eq!(body, 15 * n);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn nyu_frames_give_the_gt_rotation() {
    let Some(data) = data_dir() else { return };
    let nyu = data.join("rgbd/nyu_kinect_5");
    let v = json(&depthmine(&[
        "reconstruct",
        s(&nyu.join("color/1.png")),
        s(&nyu.join("color/2.png")),
        "--json",
    ]));
    assert_eq!(v["status"], "ok");
    // GT relative rotation from pose.txt (camera-to-world, TUM order tx ty tz qx qy qz qw).
    let poses = std::fs::read_to_string(nyu.join("pose.txt")).expect("poses");
    let q: Vec<Vec<f64>> = poses
        .lines()
        .take(2)
        .map(|l| l.split_whitespace().skip(3).map(|x| x.parse().expect("num")).collect())
        .collect();
    // TUM order: qx qy qz qw.
    let rot = |q: &[f64]| rotation_of_quaternion(q[3], q[0], q[1], q[2]);
    let (w1, w2) = (rot(&q[0]), rot(&q[1]));
    // cam2_from_cam1 rotation = R2ᵀ R1.
    let mut gt = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            gt[i][j] = (0..3).map(|k| w2[k][i] * w1[k][j]).sum();
        }
    }
    let est: Vec<[f64; 3]> = v["cam2_from_cam1"]["rotation"]
        .as_array()
        .expect("R")
        .iter()
        .map(vec3)
        .collect();
    let trace: f64 = (0..3).map(|i| (0..3).map(|k| est[i][k] * gt[i][k]).sum::<f64>()).sum();
    let err = ((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
    eprintln!(
        "nyu 1->2: rotation error {err:.3}° ({} matches, {} inliers)",
        v["num_matches"],
        v["inliers"].as_array().map_or(0, Vec::len)
    );
    assert!(err < 2.0, "rotation error {err}°");
}

#[test]
fn bad_images_are_clear_errors_never_panics() {
    let Some(data) = data_dir() else { return };
    let dir = tmp_dir("bad");
    let good = data.join("pairs/rubberwhale1.png");
    let png = std::fs::read(&good).expect("png");
    std::fs::write(dir.join("truncated.png"), &png[..png.len() / 3]).expect("write");
    std::fs::write(dir.join("text.png"), b"this is not an image").expect("write");
    image::GrayImage::new(1, 1).save(dir.join("tiny.png")).expect("write");
    let cases = [
        ("missing.png", "missing.png"),
        ("truncated.png", "truncated.png"),
        ("text.png", "text.png"),
        ("tiny.png", "1×1"),
    ];
    for (name, expected) in cases {
        let out = depthmine(&["match", s(&dir.join(name)), s(&good), "--out", s(&dir.join("m.json"))]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(expected), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    assert!(!dir.join("m.json").exists(), "no output is written for bad input");
    // A texture-less image: no keypoints, so an empty match set and a rejection with a reason.
    image::GrayImage::from_pixel(320, 240, image::Luma([128]))
        .save(dir.join("flat.png"))
        .expect("write");
    let flat = dir.join("flat.png");
    let v = json(&depthmine(&["reconstruct", s(&flat), s(&flat), "--json"]));
    assert_eq!(v["status"], "rejected");
    assert_eq!(v["reason_code"], "too_few_matches");
    assert_eq!(v["num_matches"], 0);
    let out = depthmine(&["match", s(&flat), s(&flat), "--out", s(&dir.join("flat.json"))]);
    assert!(out.status.success());
    std::fs::remove_dir_all(&dir).ok();
}
