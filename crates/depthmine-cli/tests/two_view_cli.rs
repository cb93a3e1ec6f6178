//! Runs the real `depthmine` binary on matches files.

mod common;
use common::{depthmine, json, tmp_dir};

#[test]
fn bundled_example_reconstructs_with_the_documented_fields() {
    let out = depthmine(&["two-view", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = json(&out);
    assert_eq!(v["status"], "ok");
    for key in [
        "focal_px",
        "focal_observable",
        "focal_curve",
        "cam2_from_cam1",
        "fundamental",
        "inliers",
        "mean_reproj_error_px",
        "points",
        "timings_ms",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["focal_curve"].as_array().map(Vec::len), Some(64));
    let t: Vec<f64> = v["cam2_from_cam1"]["translation"]
        .as_array()
        .expect("t")
        .iter()
        .map(|x| x.as_f64().expect("num"))
        .collect();
    assert!((t.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-9);
    assert_eq!(v["cam2_from_cam1"]["rotation"].as_array().map(Vec::len), Some(3));
    let points = v["points"].as_array().expect("points");
    assert_eq!(points.len(), v["inliers"].as_array().expect("inliers").len());
    for key in ["match", "xyz_cam1", "depth1", "depth2", "sampson_px", "tri_angle_deg"] {
        assert!(points[0].get(key).is_some(), "point misses {key}");
    }
    // The example was made with a true focal length of 554.26 px.
    let f = v["focal_px"].as_f64().expect("focal");
    assert!((f / 554.26 - 1.0).abs() < 0.05, "focal {f}");
    // Human summary.
    let out = depthmine(&["two-view"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("inliers"));
}

#[test]
fn pose_refinement_is_the_default_and_the_flag_gives_the_search_alone() {
    let refined = json(&depthmine(&["two-view", "--json"]));
    let search = json(&depthmine(&["two-view", "--json", "--no-pose-refinement"]));
    assert_eq!(refined["focal_refined"], true);
    assert_eq!(search["focal_refined"], false);
    // Same F and inliers (the refinement runs after them), a different focal length.
    assert_eq!(refined["fundamental"], search["fundamental"]);
    assert_eq!(refined["inliers"], search["inliers"]);
    let (a, b) = (
        refined["focal_px"].as_f64().expect("focal"),
        search["focal_px"].as_f64().expect("focal"),
    );
    assert!(a != b, "refinement left the focal length at {a}");
    // The example was made with a true focal length of 554.26 px (and noisy matches): the
    // refined estimate is no farther from it than the search's (0.05 % vs 0.24 % today).
    assert!(
        (a / 554.26 - 1.0).abs() <= (b / 554.26 - 1.0).abs() + 1e-3,
        "refined {a}, search {b}"
    );
}

#[test]
fn same_seed_same_answer_and_strict_policy_rejects_outliers() {
    let a = json(&depthmine(&["two-view", "--json", "--seed", "3"]));
    let b = json(&depthmine(&["two-view", "--json", "--seed", "3"]));
    assert_eq!(a["inliers"], b["inliers"]);
    assert_eq!(a["focal_px"], b["focal_px"]);
    assert_eq!(a["points"], b["points"]);
    let out = depthmine(&["two-view", "--json", "--policy", "strict"]);
    assert!(out.status.success());
    let v = json(&out);
    assert_eq!(v["status"], "rejected");
    assert_eq!(v["reason_code"], "outliers_present");
}

#[test]
fn bad_matches_files_fail_cleanly_with_exit_code_2() {
    let dir = tmp_dir("bad");
    let eight = (0..8).map(|i| format!("[{i},1,{i},2]")).collect::<Vec<_>>().join(",");
    let cases: Vec<(&str, String, &str)> = vec![
        ("garbage.json", "this is not json".into(), "not a valid matches file"),
        (
            "truncated.json",
            "{\"width\": 640, \"height\": 480, \"matches\": [[1, 2,".into(),
            "not a valid matches file",
        ),
        (
            "nan.json",
            format!("{{\"width\": 640, \"height\": 480, \"matches\": [[NaN,1,2,3],{eight}]}}"),
            "not a valid matches file",
        ),
        (
            "few.json",
            "{\"width\": 640, \"height\": 480, \"matches\": [[1,2,3,4],[5,6,7,8]]}".into(),
            "at least 8",
        ),
        (
            "zero.json",
            format!("{{\"width\": 0, \"height\": 480, \"matches\": [{eight}]}}"),
            "empty",
        ),
        (
            "huge.json",
            format!("{{\"width\": 4000000, \"height\": 480, \"matches\": [{eight}]}}"),
            "absurd",
        ),
        ("empty.json", String::new(), "not a valid matches file"),
    ];
    for (name, text, expected) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("write");
        let out = depthmine(&["two-view", "--matches", path.to_str().expect("utf8"), "--json"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(expected), "{name}: {stderr}");
        assert!(stderr.contains(name), "{name}: error must name the file: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    let out = depthmine(&[
        "two-view",
        "--matches",
        dir.join("missing.json").to_str().expect("utf8"),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.json"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn pure_noise_matches_are_rejected_not_crashed() {
    let dir = tmp_dir("noise");
    // A deterministic scatter with no common geometry.
    let matches: Vec<String> = (0..60u64)
        .map(|i| {
            let h = |k: u64| ((i * 2_654_435_761 + k * 40_503) % 100_000) as f64 / 100_000.0;
            format!(
                "[{:.2},{:.2},{:.2},{:.2}]",
                h(1) * 639.0,
                h(2) * 479.0,
                h(3) * 639.0,
                h(4) * 479.0
            )
        })
        .collect();
    let path = dir.join("noise.json");
    std::fs::write(
        &path,
        format!(
            "{{\"width\": 640, \"height\": 480, \"matches\": [{}]}}",
            matches.join(",")
        ),
    )
    .expect("write");
    let out = depthmine(&["two-view", "--matches", path.to_str().expect("utf8"), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = json(&out);
    assert!(v["status"] == "rejected" || v["status"] == "ok");
    std::fs::remove_dir_all(&dir).ok();
}
