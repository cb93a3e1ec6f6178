//! `depthmine depth train | eval | predict` on small datasets written in the YouTube3D and DIW
//! formats, resume, fine-tuning from another model, and bad input.

mod common;
use common::{depthmine, ok, s, tmp_dir};

use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};

/// Images whose bottom half is near and top half far (a floor and a wall): a YouTube3D
/// dataset (index.csv + 5×N .npy) and the same pairs as a DIW CSV (1-indexed pixels).
fn write_datasets(dir: &Path, n: usize) -> (PathBuf, PathBuf) {
    let (w, h) = (48u32, 32u32);
    let mut index = String::new();
    let mut diw = String::new();
    for k in 0..n {
        let img = RgbImage::from_fn(w, h, |x, y| {
            let v = ((x * 7 + y * 3 + k as u32 * 11) % 40) as u8;
            if y < h / 2 {
                Rgb([60 + v, 90 + v, 200])
            } else {
                Rgb([150 + v, 110 + v, 60])
            }
        });
        let video = format!("video{}", k % 3);
        std::fs::create_dir_all(dir.join("images").join(&video)).expect("mkdir");
        std::fs::create_dir_all(dir.join("annotations").join(&video)).expect("mkdir");
        let image = format!("images/{video}/{k:06}.png");
        img.save(dir.join(&image)).expect("png");
        let mut cols = Vec::new();
        for i in 0..30u32 {
            let (xa, ya) = ((i * 5) % w, (i * 3) % (h / 2)); // top: far
            let (xb, yb) = ((i * 7 + 3) % w, h / 2 + (i * 5) % (h / 2)); // bottom: near
            let (a, b, r) = if i % 2 == 0 {
                ((xa, ya), (xb, yb), 1.0)
            } else {
                ((xb, yb), (xa, ya), -1.0)
            };
            cols.push(
                [a.1, a.0, b.1, b.0]
                    .map(|v| v as f32)
                    .to_vec()
                    .into_iter()
                    .chain([r])
                    .collect::<Vec<f32>>(),
            );
            if i == 0 {
                // DIW: one pair per image, 1-indexed, relation '>' when A is farther.
                diw.push_str(&format!(
                    "{image}\n{},{},{},{},{},{w},{h}\n",
                    a.1 + 1,
                    a.0 + 1,
                    b.1 + 1,
                    b.0 + 1,
                    if r > 0.0 { ">" } else { "<" }
                ));
            }
        }
        let m = cols.len();
        let mut data = vec![0f32; 5 * m];
        for (j, c) in cols.iter().enumerate() {
            data[j] = (c[0] + 0.5) / h as f32;
            data[m + j] = (c[1] + 0.5) / w as f32;
            data[2 * m + j] = (c[2] + 0.5) / h as f32;
            data[3 * m + j] = (c[3] + 0.5) / w as f32;
            data[4 * m + j] = c[4];
        }
        let annotation = format!("annotations/{video}/{k:06}.npy");
        std::fs::write(dir.join(&annotation), depthmine_dataset::write_npy_f32(&[5, m], &data)).expect("npy");
        index.push_str(&format!("{image},{annotation}\n"));
    }
    std::fs::write(dir.join("index.csv"), index).expect("index");
    std::fs::write(dir.join("diw.csv"), diw).expect("diw");
    (dir.join("index.csv"), dir.join("diw.csv"))
}

#[test]
fn train_eval_predict_resume_init_and_bad_input() {
    let dir = tmp_dir("all");
    let (index, diw) = write_datasets(&dir, 24);
    let model = dir.join("model.dmd");
    let train = |epochs: &str, extra: &[&str]| {
        let mut a = vec![
            "depth",
            "train",
            "--train",
            s(&index),
            "--val",
            s(&diw),
            "--out",
            s(&model),
            "--size",
            "32x48",
            "--width",
            "8",
            "--depth",
            "2",
            "--epochs",
            epochs,
            "--learning-rate",
            "0.003",
            "--no-progress",
        ];
        a.extend(extra);
        depthmine(&a)
    };
    let text = ok(&train("6", &[]));
    assert!(text.contains("best validation WHDR"), "{text}");
    assert!(model.is_file() && model.with_extension("last").is_file());
    let whdr_of = |model: &Path, test: &Path| -> f64 {
        let v: serde_json::Value = serde_json::from_str(&ok(&depthmine(&[
            "depth",
            "eval",
            "--model",
            s(model),
            "--test",
            s(test),
            "--json",
        ])))
        .expect("json");
        assert!(v["pairs"].as_u64().expect("pairs") > 0);
        // The trivial rules on the same pairs: these toy labels are "the top point is farther",
        // which is exactly "the lower point is closer"; a coin flip is near 50 %.
        let rule = |name: &str| v["rules"][name].as_f64().unwrap_or_else(|| panic!("rule {name}: {v}"));
        assert!(rule("lower_is_closer") < 5.0, "{v}");
        assert!((20.0..80.0).contains(&rule("random")), "{v}");
        v["whdr"].as_f64().expect("whdr")
    };
    let whdr = |test: &Path| whdr_of(&model, test);
    let (on_index, on_diw) = (whdr(&index), whdr(&diw));
    println!("WHDR: {on_index:.1} % on the YouTube3D index, {on_diw:.1} % on the DIW CSV");
    assert!(
        on_index < 20.0 && on_diw < 20.0,
        "the top-far rule is learned: {on_index} / {on_diw}"
    );
    // Resume continues from the checkpoint (and refuses another network size).
    ok(&train("1", &["--resume"]));
    let o = depthmine(&[
        "depth",
        "train",
        "--train",
        s(&index),
        "--out",
        s(&model),
        "--size",
        "32x48",
        "--width",
        "16",
        "--depth",
        "2",
        "--resume",
        "--no-progress",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    // --init starts from another model's weights: at learning rate 0 the fine-tuned copy scores
    // exactly as its source (a fresh network would be near 50 %), and its file names the source.
    let tuned = dir.join("tuned.dmd");
    let tune = |extra: &[&str]| {
        let mut a = vec![
            "depth",
            "train",
            "--train",
            s(&index),
            "--out",
            s(&tuned),
            "--size",
            "32x48",
            "--depth",
            "2",
            "--learning-rate",
            "0",
            "--no-progress",
        ];
        a.extend(extra);
        depthmine(&a)
    };
    let init = |extra: &[&str]| {
        let mut a = vec!["--epochs", "1", "--init", s(&model)];
        a.extend(extra);
        tune(&a)
    };
    ok(&init(&["--width", "8"]));
    let source = whdr(&index);
    assert_eq!(
        whdr_of(&tuned, &index),
        source,
        "the weights came from {}",
        model.display()
    );
    let header_of = |path: &Path| -> serde_json::Value {
        let bytes = std::fs::read(path).expect("model");
        let line = String::from_utf8_lossy(&bytes)
            .lines()
            .nth(1)
            .expect("header line")
            .to_owned();
        serde_json::from_str(&line).expect("header json")
    };
    // The final file and the epoch checkpoint both name the source, and a resumed
    // fine-tuning keeps it.
    for path in [tuned.clone(), tuned.with_extension("last")] {
        let header = header_of(&path);
        assert_eq!(
            header["training"]["init"].as_str(),
            Some(s(&model)),
            "{}: {header}",
            path.display()
        );
    }
    ok(&tune(&["--width", "8", "--epochs", "2", "--resume"]));
    let header = header_of(&tuned);
    assert_eq!(
        header["training"]["init"].as_str(),
        Some(s(&model)),
        "resumed: {header}"
    );
    // Another network than the source's, or --init with --resume: refused.
    assert_eq!(init(&["--width", "16"]).status.code(), Some(2));
    assert_eq!(init(&["--width", "8", "--resume"]).status.code(), Some(2));
    assert_eq!(init(&["--width", "8", "--row-prior"]).status.code(), Some(2));
    // --row-prior: untrained (learning rate 0), the network is the rule "the lower point is
    // closer", which these toy labels are (a fresh network without it ranks near chance).
    ok(&tune(&["--width", "8", "--epochs", "1", "--row-prior"]));
    assert_eq!(header_of(&tuned)["config"]["row_prior"], true);
    let untrained = whdr_of(&tuned, &index);
    assert!(untrained < 5.0, "an untrained row-prior network scores {untrained} %");
    let png = dir.join("depth.png");
    ok(&depthmine(&[
        "depth",
        "predict",
        "--model",
        s(&model),
        s(&dir.join("images/video0/000000.png")),
        "--out",
        s(&png),
    ]));
    assert_eq!(image::open(&png).expect("png").width(), 48);

    // Bad input: a missing annotation (count mismatch), DIW coordinates out of range, a corrupt image.
    let bad_index = dir.join("bad_index.csv");
    std::fs::write(
        &bad_index,
        format!(
            "{}images/video0/000000.png,annotations/none.npy\n",
            std::fs::read_to_string(&index).expect("index")
        ),
    )
    .expect("write");
    let bad_diw = dir.join("bad_diw.csv");
    std::fs::write(&bad_diw, "images/video0/000000.png\n0,1,5,5,>,48,32\n").expect("write");
    let corrupt = dir.join("images/video0/corrupt.png");
    std::fs::write(&corrupt, b"not a png").expect("write");
    let corrupt_diw = dir.join("corrupt.csv");
    std::fs::write(&corrupt_diw, "images/video0/corrupt.png\n1,1,5,5,>,48,32\n").expect("write");
    for (test, name) in [
        (&bad_index, "none.npy"),
        (&bad_diw, "bad_diw.csv"),
        (&corrupt_diw, "corrupt.png"),
    ] {
        let o = depthmine(&["depth", "eval", "--model", s(&model), "--test", s(test)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(name), "{err}");
    }
}
