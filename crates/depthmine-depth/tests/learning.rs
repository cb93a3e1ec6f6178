//! The depth network learns a seeded toy rule (red is far, blue is near) from relative-depth
//! pairs, and a saved model predicts exactly what it predicted before saving.

use std::path::{Path, PathBuf};

use depthmine_depth::{
    cpu_device, load_model, predict, save_model, train, AugmentOptions, DepthTrainOptions, HourglassConfig, InputSize,
    PointPair, Sample, ROW_PRIOR_INITIAL_GAIN,
};
use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 32×32 image of red and blue blobs on grey and 40 pairs red-vs-blue (red farther when
/// `red_far`, else blue).
fn toy_sample(dir: &Path, k: usize, red_far: bool, rng: &mut ChaCha8Rng) -> Sample {
    let mut img = RgbImage::from_pixel(32, 32, Rgb([128, 128, 128]));
    let mut red = Vec::new();
    let mut blue = Vec::new();
    for blob in 0..6 {
        let (cx, cy) = (rng.random_range(4..28), rng.random_range(4..28));
        let is_red = blob % 2 == 0;
        for y in cy - 3..cy + 3 {
            for x in cx - 3..cx + 3 {
                img.put_pixel(x, y, if is_red { Rgb([220, 40, 40]) } else { Rgb([40, 40, 220]) });
            }
        }
    }
    for (x, y, p) in img.enumerate_pixels() {
        let c = ((x as f32 + 0.5) / 32.0, (y as f32 + 0.5) / 32.0);
        if p.0 == [220, 40, 40] {
            red.push(c);
        } else if p.0 == [40, 40, 220] {
            blue.push(c);
        }
    }
    let path = dir.join(format!("{k}-{red_far}.png"));
    img.save(&path).expect("png");
    let pairs = (0..40)
        .filter_map(|i| {
            let r = *red.get(rng.random_range(0..red.len().max(1)))?;
            let b = *blue.get(rng.random_range(0..blue.len().max(1)))?;
            let r_rel: i8 = if red_far { 1 } else { -1 };
            // Alternate which point is A, so the network cannot learn "A is farther".
            Some(if i % 2 == 0 {
                PointPair {
                    y_a: r.1,
                    x_a: r.0,
                    y_b: b.1,
                    x_b: b.0,
                    relation: r_rel,
                }
            } else {
                PointPair {
                    y_a: b.1,
                    x_a: b.0,
                    y_b: r.1,
                    x_b: r.0,
                    relation: -r_rel,
                }
            })
        })
        .collect();
    Sample { image: path, pairs }
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("depthmine-depth-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).expect("tmp");
    d
}

fn train_rule(dir: &Path, red_far: bool) -> (depthmine_depth::TrainedDepth, Vec<Sample>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let train_set: Vec<Sample> = (0..48).map(|k| toy_sample(dir, k, red_far, &mut rng)).collect();
    let val: Vec<Sample> = (100..116).map(|k| toy_sample(dir, k, red_far, &mut rng)).collect();
    train_on(train_set, val, false)
}

/// Trains the toy network (the row prior on or off) on `train_set` for 40 epochs.
fn train_on(
    train_set: Vec<Sample>,
    val: Vec<Sample>,
    row_prior: bool,
) -> (depthmine_depth::TrainedDepth, Vec<Sample>, Vec<f64>) {
    let options = DepthTrainOptions {
        size: InputSize { width: 32, height: 32 },
        network: HourglassConfig {
            width: 8,
            depth: 2,
            row_prior,
            ..Default::default()
        },
        epochs: 40,
        batch_size: 8,
        learning_rate: 3e-3,
        seed: 1,
        augment: AugmentOptions {
            max_zoom: 1.1,
            max_rotation_deg: 10.0,
            flip: true,
        },
        ..Default::default()
    };
    let device = cpu_device(true);
    let mut losses = Vec::new();
    let trained = train(
        &train_set,
        &val,
        &options,
        None,
        &device,
        |_, l| losses.push(l),
        |_, _| {},
    )
    .expect("trains");
    (trained, val, losses)
}

#[test]
fn a_few_hundred_steps_learn_either_rule_and_the_model_round_trips() {
    let dir = tmp("learn");
    // One initial network cannot rank both rules right by chance: each must be learned.
    for red_far in [true, false] {
        let (trained, val, losses) = train_rule(&dir, red_far);
        let first: f64 = losses[..6].iter().sum::<f64>() / 6.0;
        let last: f64 = losses[losses.len() - 12..].iter().sum::<f64>() / 12.0;
        let best_whdr = trained
            .history
            .iter()
            .filter_map(|e| e.val_whdr)
            .fold(f64::INFINITY, f64::min);
        println!(
            "red far = {red_far}: {} steps, loss {first:.3} → {last:.3}, best validation WHDR {best_whdr:.1} %",
            losses.len()
        );
        assert!(losses.len() >= 200);
        assert!(last < 0.5 * first, "loss {first} → {last}");
        assert!(best_whdr < 25.0, "validation WHDR {best_whdr} must be well below 50 %");
        if !red_far {
            continue;
        }
        let path = dir.join("model.dmd");
        save_model(&trained.model, &path).expect("save");
        let plain = cpu_device(false);
        let loaded = load_model(&path, &plain).expect("load");
        let img = image::open(&val[0].image).expect("image").to_rgb8();
        let a = predict(&trained.model, &img, &cpu_device(true)).expect("predict");
        let b = predict(&loaded, &img, &plain).expect("predict");
        assert_eq!(a.size, InputSize { width: 32, height: 32 });
        assert_eq!(a.depth.len(), 32 * 32);
        assert!(
            a.depth.iter().zip(&b.depth).all(|(x, y)| (x - y).abs() < 1e-5),
            "reloaded model predicts the same"
        );
        // A corrupt file is an error naming it.
        std::fs::write(dir.join("bad.dmd"), b"depthmine-depth-model\n{not json").expect("write");
        let e = load_model(&dir.join("bad.dmd"), &plain)
            .expect_err("corrupt")
            .to_string();
        assert!(e.contains("bad.dmd"), "{e}");
    }
}

/// The row prior is where training starts, not a constraint: on pairs that say the opposite of
/// "the lower point is closer" (the lower point is farther, whatever the image shows), a network
/// that starts as the rule (WHDR near 100 % on them) learns the opposite.
#[test]
fn a_row_prior_network_learns_a_rule_that_contradicts_it() {
    let dir = tmp("prior");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let sample = |k: usize, rng: &mut ChaCha8Rng| {
        let mut s = toy_sample(&dir, k, true, rng);
        s.pairs = (0..40)
            .map(|_| {
                let (y_a, y_b) = loop {
                    let (a, b) = (rng.random_range(0.05f32..0.95), rng.random_range(0.05f32..0.95));
                    if (a - b).abs() > 0.1 {
                        break (a, b);
                    }
                };
                PointPair {
                    y_a,
                    x_a: rng.random_range(0.05..0.95),
                    y_b,
                    x_b: rng.random_range(0.05..0.95),
                    // +1: A is farther, here when it is the lower point.
                    relation: if y_a > y_b { 1 } else { -1 },
                }
            })
            .collect();
        s
    };
    let train_set: Vec<Sample> = (0..48).map(|k| sample(k, &mut rng)).collect();
    let val: Vec<Sample> = (100..116).map(|k| sample(k, &mut rng)).collect();
    let rule = depthmine_depth::rule_whdr(&val, depthmine_depth::DepthRule::LowerIsCloser, 0).whdr;
    assert!(rule > 99.0, "the pairs contradict the rule: {rule} %");
    let (trained, _, _) = train_on(train_set, val, true);
    let best_whdr = trained
        .history
        .iter()
        .filter_map(|e| e.val_whdr)
        .fold(f64::INFINITY, f64::min);
    let gain = trained
        .model
        .net
        .row_prior_gain()
        .expect("a row-prior network has a gain");
    println!("row prior against its rule: best validation WHDR {best_whdr:.1} %, gain {gain:.3}");
    assert!(
        best_whdr < 25.0,
        "validation WHDR {best_whdr} must end far below the rule's {rule}"
    );
    // The gain is learned, and these pairs pull it down.
    assert!(gain < ROW_PRIOR_INITIAL_GAIN, "gain {gain}");
}
