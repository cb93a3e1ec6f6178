//! QANet's invariances and a learning test on seeded synthetic records.

use depthmine_dataset::{PointRecord, ReconstructionRecord, TimingsRecord};
use depthmine_qanet::{
    default_device, evaluate_ranking, score, train, train_grouped, train_with_pseudo, Ablation, PseudoExample,
    RecordCues, Standardization, TrainOptions,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A record whose quality q shows in its cues the way real ones do: worse reconstructions
/// have larger Sampson distances, narrower triangulation angles and larger reprojection error.
fn toy_record(rng: &mut ChaCha8Rng, q: f64) -> ReconstructionRecord {
    let n = rng.random_range(30..200);
    let points = (0..n)
        .map(|_| PointRecord {
            x1: rng.random_range(0.0..639.0),
            y1: rng.random_range(0.0..479.0),
            x2: rng.random_range(0.0..639.0),
            y2: rng.random_range(0.0..479.0),
            depth1: Some(rng.random_range(1.0..10.0)),
            depth2: Some(rng.random_range(1.0..10.0)),
            sampson_px: (1.0 - q) * rng.random_range(0.0..1.0) + rng.random_range(0.0..0.2),
            tri_angle_deg: q * rng.random_range(0.5..6.0),
        })
        .collect();
    ReconstructionRecord {
        sequence: "toy".into(),
        frames: [0, 1],
        width: 640,
        height: 480,
        focal_px: rng.random_range(300.0..900.0),
        focal_observable: true,
        mean_reproj_error_px: (1.0 - q) * 0.6 + rng.random_range(0.0..0.3),
        num_matches: n,
        points,
        gt_quality: None,
        scenario: None,
        timings_ms: TimingsRecord::default(),
    }
}

/// Held by every test that draws from burn-flex's RNG (a training, or a fresh network's
/// initial weights): it is one per process (`Backend::seed` sets it), so a test creating a
/// network in a parallel test thread between a training's seed and its network's
/// initialisation would change that training's weights, and a seeded training would not
/// repeat (seen once in CI: the two identical trainings of the pseudo-label test gave gap
/// shares 0.894 and 0.884).
fn training_lock() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn toy_set(seed: u64, n: usize) -> Vec<(RecordCues, f32)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let q = rng.random_range(0.3..1.0);
            (RecordCues::from_record(&toy_record(&mut rng, q), 512), q as f32)
        })
        .collect()
}

#[test]
fn score_ignores_point_order_and_padding() {
    let _rng = training_lock();
    let device = default_device(false);
    let model = depthmine_qanet::QaNet::new(&depthmine_qanet::Ablation::default(), &device);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let record = toy_record(&mut rng, 0.7);
    let mut shuffled = record.clone();
    shuffled.points.reverse();
    shuffled.points.rotate_left(11);
    let (a, b) = (
        RecordCues::from_record(&record, 512),
        RecordCues::from_record(&shuffled, 512),
    );
    let s = Standardization::identity();
    let ab = Ablation::default();
    let alone = score(&model, std::slice::from_ref(&a), &s, &ab, &device).expect("scores")[0];
    let permuted = score(&model, &[b], &s, &ab, &device).expect("scores")[0];
    assert!((alone - permuted).abs() < 1e-6, "{alone} vs {permuted}");
    // Batched with a record of many more points, this record is padded: its score must not move.
    let big = RecordCues::from_record(&toy_record(&mut rng, 0.2), 512);
    assert!(big.points.len() != a.points.len());
    let padded = score(&model, &[big, a], &s, &ab, &device).expect("scores")[1];
    assert!((alone - padded).abs() < 1e-5, "{alone} vs {padded}");
}

#[test]
fn training_learns_to_rank() {
    let _one_at_a_time = training_lock();
    let device = default_device(true);
    let (train_set, val_set) = (toy_set(1, 256), toy_set(2, 128));
    let options = TrainOptions {
        epochs: 12,
        seed: 3,
        ..Default::default()
    };
    let trained = train(&train_set, Some(&val_set), &options, &device, |_| {}).expect("trains");
    let first = trained.history.first().expect("epochs");
    let last = trained.history.last().expect("epochs");
    assert!(
        last.mean_loss < first.mean_loss * 0.9,
        "loss {} -> {}",
        first.mean_loss,
        last.mean_loss
    );
    let cues: Vec<RecordCues> = val_set.iter().map(|(c, _)| c.clone()).collect();
    let q: Vec<f64> = val_set.iter().map(|(_, q)| f64::from(*q)).collect();
    let r = evaluate_ranking(
        &score(
            &trained.model,
            &cues,
            &trained.standardization,
            &trained.ablation,
            &device,
        )
        .expect("scores"),
        &q,
    );
    eprintln!(
        "toy validation: AUC {:.2} (random {:.2}, upper {:.2}), gap share {:.3}",
        r.auc, r.auc_random, r.auc_upper, r.gap_share
    );
    assert!(r.gap_share > 0.5, "gap share {}", r.gap_share);
    // Same seed, same model.
    let again = train(&train_set, Some(&val_set), &options, &device, |_| {}).expect("trains");
    let r2 = evaluate_ranking(
        &score(&again.model, &cues, &again.standardization, &again.ablation, &device).expect("scores"),
        &q,
    );
    assert_eq!(r.auc, r2.auc);
    // The model file round-trips to the same scores; other versions are refused.
    let json = depthmine_qanet::model_file::to_json(
        &trained.model,
        &trained.standardization,
        &trained.ablation,
        serde_json::json!({"test": true}),
    )
    .expect("json");
    let loaded = depthmine_qanet::model_file::from_json(&json, "test", &device).expect("load");
    let s3 = score(&loaded.model, &cues, &loaded.standardization, &loaded.ablation, &device).expect("scores");
    let s1 = score(
        &trained.model,
        &cues,
        &trained.standardization,
        &trained.ablation,
        &device,
    )
    .expect("scores");
    assert_eq!(s1, s3);
    let other = json.replace("\"version\":1", "\"version\":99");
    let err = depthmine_qanet::model_file::from_json(&other, "old.json", &device)
        .expect_err("version")
        .to_string();
    assert!(err.contains("old.json") && err.contains("version 99"), "{err}");
}

#[test]
fn cpu_scoring_equals_the_burn_network() {
    let _rng = training_lock();
    let device = default_device(false);
    let model = depthmine_qanet::shipped_model(&device).expect("shipped model");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut records: Vec<ReconstructionRecord> = (0..150)
        .map(|i| toy_record(&mut rng, f64::from(i % 10) / 10.0))
        .collect();
    // Varying point counts across one chunk, and a record without points.
    records[3].points.clear();
    records[70].points.truncate(1);
    let cpu = model.score_records(&records);
    let burn = model.score_records_burn(&records, &device).expect("scores");
    assert_eq!(cpu.len(), records.len());
    for (i, (a, b)) in cpu.iter().zip(&burn).enumerate() {
        assert!(
            (a - b).abs() < 1e-4 * (1.0 + b.abs()),
            "record {i}: cpu {a} vs burn {b}"
        );
    }
    assert!(
        cpu.iter().any(|&s| (s - cpu[0]).abs() > 1e-3),
        "scores differ between records"
    );
}

/// Gap share of `trained` on `set`.
fn gap_share(trained: &depthmine_qanet::Trained, set: &[(RecordCues, f32)], device: &depthmine_qanet::Device) -> f64 {
    let cues: Vec<RecordCues> = set.iter().map(|(c, _)| c.clone()).collect();
    let q: Vec<f64> = set.iter().map(|(_, q)| f64::from(*q)).collect();
    let s = score(
        &trained.model,
        &cues,
        &trained.standardization,
        &trained.ablation,
        device,
    )
    .expect("scores");
    evaluate_ranking(&s, &q).gap_share
}

#[test]
fn pseudo_labels_teach_what_scarce_gt_does_not() {
    let _one_at_a_time = training_lock();
    let device = default_device(true);
    // 4 GT examples: too few to learn the ranking; 384 unlabelled ones in 12 "videos" whose
    // stand-in label follows the true quality with noise (as consistency does on real video).
    let (gt, val_set) = (toy_set(21, 4), toy_set(22, 128));
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let pseudo: Vec<PseudoExample> = toy_set(24, 384)
        .into_iter()
        .enumerate()
        .map(|(i, (cues, q))| PseudoExample {
            cues,
            label: (q + rng.random_range(-0.1..0.1)).clamp(0.0, 1.0),
            group: i % 12,
        })
        .collect();
    let options = TrainOptions {
        epochs: 8,
        seed: 3,
        ..Default::default()
    };
    let alone = train(&gt, Some(&val_set), &options, &device, |_| {}).expect("trains");
    let with = train_with_pseudo(&gt, &pseudo, Some(&val_set), &options, &device, |_| {}).expect("trains");
    let (a, w) = (
        gap_share(&alone, &val_set, &device),
        gap_share(&with, &val_set, &device),
    );
    // Labels that contradict the truth, weighted heavily, make it worse than GT alone: the
    // pseudo batches are trained on, not ignored.
    let inverted: Vec<PseudoExample> = pseudo
        .iter()
        .map(|p| PseudoExample {
            label: 1.0 - p.label,
            ..p.clone()
        })
        .collect();
    let heavy = TrainOptions {
        pseudo_weight: 4.0,
        ..options.clone()
    };
    let misled = train_with_pseudo(&gt, &inverted, None, &heavy, &device, |_| {}).expect("trains");
    let m = gap_share(&misled, &val_set, &device);
    eprintln!("gap share: 4 GT records {a:.3}, with 384 pseudo-labelled {w:.3}, inverted labels {m:.3}");
    assert!(w > a + 0.05 && w > 0.5, "pseudo-labels did not help: {a:.3} -> {w:.3}");
    assert!(m < a && m < 0.0, "inverted pseudo-labels: {m:.3} (GT alone {a:.3})");
    // No pseudo examples: exactly `train`.
    let same = train_with_pseudo(&gt, &[], Some(&val_set), &options, &device, |_| {}).expect("trains");
    assert_eq!(gap_share(&same, &val_set, &device), a);
}

/// `n` records of quality exactly `q` (so no pair within them is a training pair).
fn constant_set(seed: u64, n: usize, q: f64) -> Vec<(RecordCues, f32)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| (RecordCues::from_record(&toy_record(&mut rng, q), 512), q as f32))
        .collect()
}

#[test]
fn pairs_within_group_never_compare_two_groups() {
    let _one_at_a_time = training_lock();
    let device = default_device(true);
    // Two groups, each of one quality: every training pair would compare the groups.
    let (good, bad) = (constant_set(41, 48, 0.9), constant_set(42, 48, 0.3));
    let set: Vec<(RecordCues, f32)> = good.iter().chain(&bad).cloned().collect();
    let groups: Vec<usize> = (0..set.len()).map(|i| usize::from(i >= good.len())).collect();
    let options = |within| TrainOptions {
        epochs: 4,
        seed: 5,
        pairs_within_group: within,
        ..Default::default()
    };
    let mixed = train_grouped(&set, &groups, &[], None, &options(false), &device, |_| {}).expect("trains");
    assert!(mixed.history.iter().all(|e| e.mean_loss > 0.0), "{:?}", mixed.history);
    assert!(
        gap_share(&mixed, &set, &device) > 0.5,
        "mixed batches learn the groups' levels"
    );
    let within = train_grouped(&set, &groups, &[], None, &options(true), &device, |_| {}).expect("trains");
    assert!(
        within.history.iter().all(|e| e.mean_loss == 0.0),
        "no pair within a group, so no loss: {:?}",
        within.history
    );
    // With qualities that vary inside each group it learns to rank within them.
    let (a, b) = (toy_set(43, 160), toy_set(44, 160));
    let varied: Vec<(RecordCues, f32)> = a.iter().chain(&b).cloned().collect();
    let groups: Vec<usize> = (0..varied.len()).map(|i| usize::from(i >= a.len())).collect();
    let options = TrainOptions {
        epochs: 12,
        ..options(true)
    };
    let trained = train_grouped(&varied, &groups, &[], None, &options, &device, |_| {}).expect("trains");
    let val = toy_set(45, 128);
    assert!(
        gap_share(&trained, &val, &device) > 0.5,
        "gap share {}",
        gap_share(&trained, &val, &device)
    );
}

/// A record whose quality shows only in its depths: a share `q` of its points lie on a floor
/// seen from above (the lower in the image, the nearer), the rest at random depths; positions,
/// Sampson distances, angles, focal and reprojection error say nothing about `q`.
fn depth_only_record(rng: &mut ChaCha8Rng, q: f64) -> ReconstructionRecord {
    let mut r = toy_record(rng, 0.5);
    for p in &mut r.points {
        let on_floor = rng.random_bool(q);
        let depth = if on_floor {
            1.0 + 9.0 * (1.0 - p.y1 / 479.0)
        } else {
            rng.random_range(1.0..10.0)
        };
        p.depth1 = Some(depth);
        p.depth2 = Some(depth * rng.random_range(0.95..1.05));
        p.sampson_px = rng.random_range(0.0..0.5);
        p.tri_angle_deg = rng.random_range(0.5..6.0);
    }
    r.mean_reproj_error_px = rng.random_range(0.0..0.6);
    r
}

fn depth_only_set(seed: u64, n: usize) -> (Vec<ReconstructionRecord>, Vec<(RecordCues, f32)>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let records: Vec<(ReconstructionRecord, f64)> = (0..n)
        .map(|_| {
            let q = rng.random_range(0.0..1.0);
            (depth_only_record(&mut rng, q), q)
        })
        .collect();
    let examples = records
        .iter()
        .map(|(r, q)| (RecordCues::from_record(r, 512), *q as f32))
        .collect();
    (records.into_iter().map(|(r, _)| r).collect(), examples)
}

#[test]
fn the_depth_cue_teaches_what_positions_alone_cannot() {
    let _one_at_a_time = training_lock();
    let device = default_device(true);
    let ((_, train_set), (val_records, val_set)) = (depth_only_set(51, 256), depth_only_set(52, 128));
    let options = |no_depth| TrainOptions {
        epochs: 12,
        seed: 3,
        ablation: Ablation {
            no_depth,
            ..Ablation::default()
        },
        ..Default::default()
    };
    let paper = train(&train_set, Some(&val_set), &options(true), &device, |_| {}).expect("trains");
    let with = train(&train_set, Some(&val_set), &options(false), &device, |_| {}).expect("trains");
    let (p, w) = (
        gap_share(&paper, &val_set, &device),
        gap_share(&with, &val_set, &device),
    );
    eprintln!("depth-only quality: gap share {p:.3} with the paper's cues, {w:.3} with the depth cue");
    assert!(w > 0.5, "the depth cue did not teach the ranking: {w:.3}");
    assert!(p < 0.3, "the paper's cues should not see it: {p:.3}");
    // The depth model's file says so, round-trips, and its CPU scores equal burn's.
    let json = depthmine_qanet::model_file::to_json(
        &with.model,
        &with.standardization,
        &with.ablation,
        serde_json::json!({"test": true}),
    )
    .expect("json");
    let loaded = depthmine_qanet::model_file::from_json(&json, "depth.json", &device).expect("load");
    assert!(!loaded.ablation.no_depth);
    let (cpu, burn) = (
        loaded.score_records(&val_records),
        loaded.score_records_burn(&val_records, &device).expect("scores"),
    );
    for (i, (a, b)) in cpu.iter().zip(&burn).enumerate() {
        assert!(
            (a - b).abs() < 1e-4 * (1.0 + b.abs()),
            "record {i}: cpu {a} vs burn {b}"
        );
    }
    let q: Vec<f64> = val_set.iter().map(|(_, q)| f64::from(*q)).collect();
    assert!((evaluate_ranking(&cpu, &q).gap_share - w).abs() < 1e-3);
    // Claiming the paper's cues for the depth model's weights is refused, naming the file.
    let v: serde_json::Value = serde_json::from_str(&json).expect("json");
    let mut lied = v.clone();
    lied["ablation"]["no_depth"] = serde_json::json!(true);
    let e = depthmine_qanet::model_file::from_json(&lied.to_string(), "lied.json", &device)
        .expect_err("widths")
        .to_string();
    assert!(e.contains("lied.json") && e.contains("widths"), "{e}");
}
