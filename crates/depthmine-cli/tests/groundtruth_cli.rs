//! `depthmine synth` and `depthmine qanet build-set` end to end.

mod common;
use common::{depthmine, json, ok, s, tmp_dir};

use std::path::{Path, PathBuf};

#[test]
fn synth_then_build_set_gives_scored_records() {
    let dir = tmp_dir("set");
    let seqs: Vec<PathBuf> = [(7, "general"), (8, "moving_objects")]
        .iter()
        .map(|(seed, scenario)| {
            let out = dir.join(format!("seq{seed}"));
            ok(&depthmine(&[
                "synth",
                "--out",
                s(&out),
                "--seed",
                &seed.to_string(),
                "--frames",
                "12",
                "--scenario",
                scenario,
            ]));
            assert!(
                out.join("groundtruth.txt").is_file()
                    && out.join("rgb/0011.png").is_file()
                    && out.join("depth/0011.png").is_file()
            );
            out
        })
        .collect();
    assert!(seqs[1].join("mask.txt").is_file(), "moving objects come with masks");
    // An existing output folder is never overwritten.
    let again = depthmine(&["synth", "--out", s(&seqs[0]), "--seed", "9"]);
    assert_eq!(
        again.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let set = dir.join("set.jsonl");
    let stdout = ok(&depthmine(&[
        "qanet",
        "build-set",
        "--rgbd",
        s(&seqs[0]),
        s(&seqs[1]),
        "--pairs-per-sequence",
        "6",
        "--gap",
        "2:6",
        "--out",
        s(&set),
        "--no-progress",
    ]));
    assert!(stdout.contains("per scenario"), "{stdout}");
    let records: Vec<serde_json::Value> = std::fs::read_to_string(&set)
        .expect("set")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json line"))
        .collect();
    assert!(records.len() >= 6, "{} records", records.len());
    for r in &records {
        for key in [
            "sequence",
            "frames",
            "width",
            "height",
            "focal_px",
            "mean_reproj_error_px",
            "points",
            "gt_quality",
            "scenario",
            "timings_ms",
        ] {
            assert!(r.get(key).is_some(), "record misses {key}");
        }
        let q = r["gt_quality"]["mean"].as_f64().expect("quality");
        assert!((0.0..=1.0).contains(&q));
        let op = r["gt_quality"]["ordered_pairs"]
            .as_f64()
            .expect("ordered-pair agreement");
        assert!((0.0..=1.0).contains(&op));
        let p = &r["points"][0];
        for key in [
            "x1",
            "y1",
            "x2",
            "y2",
            "depth1",
            "depth2",
            "sampson_px",
            "tri_angle_deg",
        ] {
            assert!(p.get(key).is_some(), "point misses {key}");
        }
    }
    // The pairs the miner could write leave out the nearly equal depths, where a wrong
    // reconstruction's order is most often wrong: on renders they agree more than all pairs.
    let mean_of = |key: &str| {
        records
            .iter()
            .map(|r| r["gt_quality"][key].as_f64().expect(key))
            .sum::<f64>()
            / records.len() as f64
    };
    assert!(
        mean_of("ordered_pairs") > mean_of("mean"),
        "ordered pairs {} vs all pairs {}",
        mean_of("ordered_pairs"),
        mean_of("mean")
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("set.summary.json")).expect("summary")).expect("json");
    assert_eq!(summary["records"].as_u64(), Some(records.len() as u64));
    assert!(std::fs::read_to_string(dir.join("set.quality.svg"))
        .expect("svg")
        .starts_with("<svg"));
    // Same seed, same set.
    let set2 = dir.join("set2.jsonl");
    ok(&depthmine(&[
        "qanet",
        "build-set",
        "--rgbd",
        s(&seqs[0]),
        s(&seqs[1]),
        "--pairs-per-sequence",
        "6",
        "--gap",
        "2:6",
        "--out",
        s(&set2),
        "--no-progress",
    ]));
    let strip = |p: &Path| -> Vec<serde_json::Value> {
        std::fs::read_to_string(p)
            .expect("set")
            .lines()
            .map(|l| {
                let mut v: serde_json::Value = serde_json::from_str(l).expect("json");
                v.as_object_mut().expect("object").remove("timings_ms");
                v
            })
            .collect()
    };
    assert_eq!(strip(&set), strip(&set2));
    // Cross-reconstruction consistency: the reconstructions sharing a frame find their shared
    // keypoints (by exact coordinates) and mostly agree on their depth order.
    let c = json(&depthmine(&["qanet", "consistency", "--data", s(&set), "--json"]));
    let with = c["with_partner"].as_u64().expect("with_partner");
    assert!(with >= 2, "{c}");
    assert_eq!(c["judged"].as_u64(), Some(with), "every record has GT quality");
    let agreement = c["mean_agreement"].as_f64().expect("agreement");
    assert!((0.5..=1.0).contains(&agreement), "{c}");
    assert!(c["rankings"]["qanet+consistency"]["auc"].as_f64().is_some(), "{c}");
    // Per record (--out): one line per record in input order, an agreement exactly where there
    // is a partner, the record's own GT quality.
    let per = dir.join("consistency.jsonl");
    json(&depthmine(&[
        "qanet",
        "consistency",
        "--data",
        s(&set),
        "--out",
        s(&per),
        "--json",
    ]));
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&per)
        .expect("per-record file")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json line"))
        .collect();
    assert_eq!(lines.len(), records.len());
    for (i, (l, r)) in lines.iter().zip(&records).enumerate() {
        assert_eq!(l["record"].as_u64(), Some(i as u64));
        assert_eq!(l["gt_quality"], r["gt_quality"]["mean"]);
        assert!(l["qanet_score"].as_f64().is_some_and(f64::is_finite));
        assert_eq!(l["agreement"].is_null(), l["partners"].as_u64() == Some(0), "{l}");
    }
    assert_eq!(lines.iter().filter(|l| !l["agreement"].is_null()).count() as u64, with);
    // Calibration on the set itself: a target of 0 keeps everything; an unreachable one none.
    let cal = |target: &str| {
        json(&depthmine(&[
            "qanet",
            "calibrate",
            "--train",
            s(&set),
            "--test",
            s(&set),
            "--target-quality",
            target,
            "--json",
        ]))
    };
    let all = cal("0");
    assert_eq!(all["test_yield"].as_f64(), Some(1.0), "{all}");
    assert!(all["mae_calibrated"].as_f64().is_some_and(f64::is_finite));
    assert!(cal("1.01")["tau"].is_null());
    // The relative rule keeps at least its share (ties round up), and all at a fraction of 1.
    let top = all["top_fraction_test_yield"].as_f64().expect("top yield");
    assert!((0.3..=1.0).contains(&top), "{all}");
    assert!(all["top_fraction_test_precision"].as_f64().is_some_and(f64::is_finite));
    // Counted on the pairs the miner could write: no ranking's top fraction beats the oracle's
    // (ranked by that figure itself), and keeping everything gives the set's mean.
    let op = &all["ordered_pairs"];
    let oracle = op["oracle_top_fraction"].as_f64().expect("oracle");
    for rule in ["top_fraction", "top_fraction_fused", "test_mean"] {
        let v = op[rule].as_f64().expect(rule);
        assert!((0.0..=oracle + 1e-12).contains(&v), "{rule} {v} vs oracle {oracle}");
    }
    // The hand-made rankings of the set, against its upper bound and random.
    let v: serde_json::Value =
        serde_json::from_str(&ok(&depthmine(&["qanet", "baselines", "--data", s(&set), "--json"]))).expect("json");
    let (upper, random) = (
        v["auc_upper"].as_f64().expect("upper"),
        v["auc_random"].as_f64().expect("random"),
    );
    assert!(upper >= random);
    for name in [
        "reprojection_error",
        "inlier_count",
        "median_triangulation_angle",
        "focal_observability",
    ] {
        let auc = v["baselines"][name]["auc"].as_f64().expect("auc");
        assert!(auc <= upper + 1e-9, "{name}");
    }
    // Train a (tiny) model and evaluate it: the documented JSON keys, and a model file from
    // another version is refused with its name.
    let train_model = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "qanet",
            "train",
            "--train",
            s(&set),
            "--val",
            s(&set),
            "--out",
            s(out),
            "--epochs",
            "2",
            "--no-progress",
        ];
        args.extend_from_slice(extra);
        ok(&depthmine(&args));
    };
    let model = dir.join("model.json");
    train_model(&model, &[]);
    // Trained with each sequence's reconstructions ranked only among themselves: the model
    // file says so, and it is another model.
    let within = dir.join("model_within.json");
    train_model(&within, &["--pairs-within-sequence"]);
    let options_of = |p: &Path| {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).expect("model")).expect("json");
        v["training"]["options"]["pairs_within_group"].as_bool()
    };
    assert_eq!((options_of(&model), options_of(&within)), (Some(false), Some(true)));
    // The model file ends with its training details; everything before them is the network.
    let weights = |p: &Path| {
        let text = std::fs::read_to_string(p).expect("model");
        text.split("\"training\"").next().map(str::to_owned)
    };
    assert_ne!(weights(&model), weights(&within), "the weights differ");
    let e: serde_json::Value = serde_json::from_str(&ok(&depthmine(&[
        "qanet",
        "eval",
        "--model",
        s(&model),
        "--data",
        s(&set),
        "--json",
        "--bootstrap",
        "200",
    ])))
    .expect("json");
    // The bootstrap interval holds the point figure's neighbourhood and every hand-made ranking.
    let b = &e["bootstrap"];
    let (low, high) = (
        b["qanet"]["low"].as_f64().expect("low"),
        b["qanet"]["high"].as_f64().expect("high"),
    );
    assert!(
        low <= b["qanet"]["median"].as_f64().expect("median") && low < high,
        "{b}"
    );
    assert_eq!(b["resamples"].as_u64(), Some(200));
    assert_eq!(
        b["baselines"].as_object().map(|m| m.len()),
        e["baselines"].as_object().map(|m| m.len())
    );
    let best = b["qanet"]["best_share"].as_f64().expect("best_share");
    assert!((0.0..=1.0).contains(&best));
    for key in [
        "auc",
        "auc_upper",
        "auc_random",
        "gap_share",
        "top10",
        "top20",
        "baselines",
    ] {
        assert!(e.get(key).is_some(), "eval misses {key}");
    }
    // The shipped model needs no --model; the report has the curves and the table.
    let report = dir.join("report");
    ok(&depthmine(&[
        "qanet",
        "eval",
        "--data",
        s(&set),
        "--report",
        s(&report),
    ]));
    for f in ["curves.svg", "curves.png", "table.md", "table.json"] {
        assert!(report.join(f).is_file(), "report misses {f}");
    }
    // Table 3: six retrained variants, one column per test set.
    let ablate = dir.join("ablate");
    let table = ok(&depthmine(&[
        "qanet",
        "ablate",
        "--train",
        s(&set),
        "--test",
        s(&set),
        "--report",
        s(&ablate),
        "--epochs",
        "1",
        "--no-progress",
    ]));
    for row in [
        "-2D",
        "-Sam",
        "-Ang",
        "-Focal",
        "-RepErr",
        "**Full**",
        "Upperbound",
        "Random Ranking",
    ] {
        assert!(table.contains(&format!("| {row} |")), "{row} missing in\n{table}");
    }
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ablate.join("table.json")).expect("table.json")).expect("json");
    assert_eq!(t["variants"].as_array().map(Vec::len), Some(6));
    let no_focal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ablate.join("qanet-nofocal.json")).expect("model"))
            .expect("json");
    assert_eq!(no_focal["ablation"]["no_focal"], true);
    let scored = dir.join("scored.jsonl");
    ok(&depthmine(&["qanet", "score", "--data", s(&set), "--out", s(&scored)]));
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&scored)
        .expect("scored")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert_eq!(lines.len(), records.len());
    assert!(lines
        .iter()
        .all(|l| l["qanet_score"].as_f64().is_some_and(f64::is_finite)));
    let old = dir.join("old.json");
    std::fs::write(
        &old,
        std::fs::read_to_string(&model)
            .expect("model")
            .replace("\"version\":1", "\"version\":0"),
    )
    .expect("write");
    let out = depthmine(&["qanet", "eval", "--model", s(&old), "--data", s(&set)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("old.json"));
    // Bad records are errors naming the line.
    let text = std::fs::read_to_string(&set).expect("set");
    let first = text.lines().next().expect("a record");
    let mut no_points: serde_json::Value = serde_json::from_str(first).expect("json");
    no_points["points"] = serde_json::json!([]);
    for (name, body, expected) in [
        (
            "malformed.jsonl",
            format!("{first}\n{{\"sequence\": 3}}\n"),
            ":2: not a reconstruction record",
        ),
        ("nopoints.jsonl", format!("{no_points}\n"), ":1: record has no points"),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, body).expect("write");
        let out = depthmine(&["qanet", "baselines", "--data", s(&p)]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(expected), "{name}: {stderr}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn build_set_reports_unreadable_inputs() {
    let dir = tmp_dir("bad");
    std::fs::create_dir_all(dir.join("empty")).expect("dir");
    let out = depthmine(&[
        "qanet",
        "build-set",
        "--rgbd",
        s(&dir.join("empty")),
        s(&dir.join("missing")),
        "--out",
        s(&dir.join("x.jsonl")),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no readable sequence"), "{stderr}");
    assert!(stderr.contains("rgb.txt"), "the error names the missing file: {stderr}");
    assert!(!dir.join("x.jsonl").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn synth_draws_a_lens_per_sequence_and_refuses_impossible_ones() {
    let dir = tmp_dir("lens");
    let render = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let mut args = vec![
            "synth",
            "--out",
            s(&out),
            "--seed",
            "21",
            "--frames",
            "3",
            "--scenario",
            "general",
        ];
        args.extend_from_slice(extra);
        let stdout = ok(&depthmine(&args));
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("scenario.json")).expect("scenario.json"))
                .expect("json");
        (out, stdout, meta)
    };
    let (pinhole, _, pinhole_meta) = render("pinhole", &[]);
    assert_eq!(pinhole_meta["lens"]["k1"].as_f64(), Some(0.0));
    assert_eq!(pinhole_meta["lens"]["readout_frames"].as_f64(), Some(0.0));
    let (lens, stdout, meta) = render("lens", &["--distortion", "0.1", "--rolling-shutter", "1"]);
    let k1 = meta["lens"]["k1"].as_f64().expect("k1");
    let readout = meta["lens"]["readout_frames"].as_f64().expect("readout");
    assert!(
        k1 != 0.0 && k1.abs() <= 0.1 && readout > 0.0 && readout <= 1.0,
        "{meta}"
    );
    assert!(
        stdout.contains("distortion k1") && stdout.contains("rolling shutter"),
        "{stdout}"
    );
    let bytes = |p: &Path| std::fs::read(p).expect("frame");
    assert_ne!(bytes(&pinhole.join("rgb/0001.png")), bytes(&lens.join("rgb/0001.png")));
    // The same scene: poses and intrinsics do not depend on the lens.
    for file in ["groundtruth.txt", "intrinsics.txt"] {
        assert_eq!(bytes(&pinhole.join(file)), bytes(&lens.join(file)), "{file}");
    }
    let (tilted, stdout, meta) = render("tilted", &["--tilt", "20"]);
    let pitch = meta["tilt"]["pitch_rad"].as_f64().expect("pitch");
    assert!(pitch != 0.0 && pitch.abs() <= 20f64.to_radians(), "{meta}");
    assert!(stdout.contains("pitch"), "{stdout}");
    assert_eq!(
        meta["tilt"],
        serde_json::json!({"pitch_rad": pitch, "roll_rad": meta["tilt"]["roll_rad"]})
    );
    assert_eq!(pinhole_meta["tilt"]["pitch_rad"].as_f64(), Some(0.0));
    // Another view of the same scene: the poses turn, the intrinsics stay.
    assert_ne!(
        bytes(&pinhole.join("groundtruth.txt")),
        bytes(&tilted.join("groundtruth.txt"))
    );
    assert_eq!(
        bytes(&pinhole.join("intrinsics.txt")),
        bytes(&tilted.join("intrinsics.txt"))
    );
    for bad in [
        "--distortion=0.5",
        "--rolling-shutter=2",
        "--distortion=-0.1",
        "--tilt=60",
        "--tilt=-5",
    ] {
        let out = dir.join("bad");
        let r = depthmine(&["synth", "--out", s(&out), "--frames", "3", bad]);
        assert_eq!(r.status.code(), Some(2), "{bad:?}");
        assert!(String::from_utf8_lossy(&r.stderr).contains("bound"), "{bad:?}");
        assert!(!out.exists(), "nothing is written for {bad:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
