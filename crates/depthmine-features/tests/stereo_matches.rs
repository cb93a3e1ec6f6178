//! Matches on the real Middlebury pairs, checked against their ground-truth
//! disparity: a match (x1, y1) ↔ (x2, y2) is correct when x2 is within 2 px of
//! x1 − d(x1, y1) and y2 within 2 px of y1. Skips when shared/data is absent.

use std::path::{Path, PathBuf};

use depthmine_features::{extract_features, match_features, Backend, GrayImage, MatchOptions, SiftOptions};
use depthmine_groundtruth::{locate_shared_data, read_pfm};

fn data_dir() -> Option<PathBuf> {
    let dir = locate_shared_data(Path::new(env!("CARGO_MANIFEST_DIR")));
    if dir.is_none() {
        eprintln!("skipping: shared/data not found (set DEPTHMINE_SHARED_DATA)");
    }
    dir
}

struct Score {
    matches: usize,
    with_gt: usize,
    correct: usize,
}

fn score_pair(dir: &Path, backend: Backend) -> Score {
    let img1 = GrayImage::read(&dir.join("im0.png")).expect("im0");
    let img2 = GrayImage::read(&dir.join("im1.png")).expect("im1");
    let disp = read_pfm(&dir.join("disp0.pfm")).expect("disp0");
    assert_eq!((disp.width as u32, disp.height as u32), (img1.width, img1.height));
    let opts = SiftOptions::default();
    let f1 = extract_features(&img1, &opts, backend).expect("features 1");
    let f2 = extract_features(&img2, &opts, backend).expect("features 2");
    let matches = match_features(&f1, &f2, &MatchOptions::default()).expect("matches");
    let (mut with_gt, mut correct) = (0, 0);
    for m in &matches {
        let (a, b) = (f1.keypoints[m.index1], f2.keypoints[m.index2]);
        let (xi, yi) = (a.x.round() as usize, a.y.round() as usize);
        if xi >= disp.width || yi >= disp.height {
            continue;
        }
        let d = disp.get(xi, yi, 0);
        if !d.is_finite() {
            continue;
        }
        with_gt += 1;
        if ((a.x - d) - b.x).abs() <= 2.0 && (a.y - b.y).abs() <= 2.0 {
            correct += 1;
        }
    }
    Score {
        matches: matches.len(),
        with_gt,
        correct,
    }
}

#[test]
fn middlebury_matches_agree_with_gt_disparity() {
    let Some(data) = data_dir() else { return };
    for backend in Backend::available() {
        for name in ["motorcycle", "cones"] {
            let s = score_pair(&data.join("stereo").join(name), backend);
            let share = s.correct as f64 / s.with_gt.max(1) as f64;
            eprintln!(
                "{name} ({}): {} matches, {} with GT, {} correct ({:.1} %)",
                backend.name(),
                s.matches,
                s.with_gt,
                s.correct,
                100.0 * share
            );
            assert!(s.with_gt > 200, "{name}: too few matches with GT ({})", s.with_gt);
            assert!(share >= 0.90, "{name}: only {:.1} % correct", 100.0 * share);
        }
    }
}

#[test]
fn same_images_and_options_give_identical_features_and_matches() {
    let Some(data) = data_dir() else { return };
    let img = GrayImage::read(&data.join("pairs/rubberwhale1.png")).expect("image");
    let img2 = GrayImage::read(&data.join("pairs/rubberwhale2.png")).expect("image");
    for backend in Backend::available() {
        let a = extract_features(&img, &SiftOptions::default(), backend).expect("a");
        let b = extract_features(&img, &SiftOptions::default(), backend).expect("b");
        assert_eq!(a, b);
        let c = extract_features(&img2, &SiftOptions::default(), backend).expect("c");
        let m1 = match_features(&a, &c, &MatchOptions::default()).expect("m1");
        let m2 = match_features(&b, &c, &MatchOptions::default()).expect("m2");
        assert_eq!(m1, m2);
        assert!(m1.len() > 50, "{}", m1.len());
    }
}
