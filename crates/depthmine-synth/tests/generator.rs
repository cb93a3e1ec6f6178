//! The generator's output read back through the TUM reader: static scenes reproject
//! exactly, moving objects are where reprojection fails, and a seed fixes every byte.

use std::path::{Path, PathBuf};

use depthmine_groundtruth::{reprojection_check, RgbdSequence, TumSequence};
use depthmine_synth::{write_sequence, Scenario, SynthOptions};

fn tmp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("depthmine-synth-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

fn generate(dir: &Path, seed: u64, scenario: Scenario, frames: usize) -> TumSequence {
    let options = SynthOptions {
        seed,
        frames,
        scenario: Some(scenario),
        ..Default::default()
    };
    write_sequence(dir, &options, &[]).expect("generate");
    TumSequence::open(dir, None).expect("read back")
}

#[test]
fn static_scenes_reproject_within_one_percent() {
    for (seed, scenario) in [
        (1, Scenario::General),
        (2, Scenario::Forward),
        (3, Scenario::Sideways),
        (4, Scenario::RepetitiveTexture),
    ] {
        let dir = tmp_dir(&format!("static{seed}"));
        let seq = generate(&dir, seed, scenario, 8);
        let a = seq.load(0).expect("0");
        for j in [3, 7] {
            let b = seq.load(j).expect("j");
            let c = reprojection_check(&a, &b, 0.01, 1).expect("poses");
            eprintln!(
                "{} seed {seed} 0->{j}: {:.3} % of {}",
                scenario.name(),
                100.0 * c.fraction(),
                c.compared
            );
            assert!(c.compared > 20_000);
            assert!(c.fraction() >= 0.99, "{}: {}", scenario.name(), c.fraction());
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}

/// A tilted camera (`tilt_max_deg`) keeps depth and poses exact: the renders reproject as
/// the level ones do, and the poses are the level ones turned by the drawn tilt.
#[test]
fn tilted_cameras_reproject_and_turn_the_level_poses() {
    let (level_dir, tilted_dir) = (tmp_dir("level"), tmp_dir("tilted"));
    let options = SynthOptions {
        seed: 11,
        frames: 8,
        scenario: Some(Scenario::General),
        ..Default::default()
    };
    let tilted_options = SynthOptions {
        tilt_max_deg: 30.0,
        ..options.clone()
    };
    write_sequence(&level_dir, &options, &[]).expect("level");
    let summary = write_sequence(&tilted_dir, &tilted_options, &[]).expect("tilted");
    assert!(summary.tilt.pitch_rad.abs() > 1f64.to_radians(), "{:?}", summary.tilt);
    let (level, tilted) = (
        TumSequence::open(&level_dir, None).expect("read back"),
        TumSequence::open(&tilted_dir, None).expect("read back"),
    );
    let (a, b) = (tilted.load(0).expect("0"), tilted.load(7).expect("7"));
    let c = reprojection_check(&a, &b, 0.01, 1).expect("poses");
    let (la, lb) = (level.load(0).expect("0"), level.load(7).expect("7"));
    let lc = reprojection_check(&la, &lb, 0.01, 1).expect("poses");
    // The tilted frames with the level poses: what a tilt left out of the poses would give.
    let (mut wa, mut wb) = (a.clone(), b.clone());
    (wa.world_from_cam, wb.world_from_cam) = (la.world_from_cam, lb.world_from_cam);
    let wrong = reprojection_check(&wa, &wb, 0.01, 1).expect("poses");
    eprintln!(
        "0->7 reprojecting: tilted {:.4} of {}, level {:.4}, tilted depth with level poses {:.4}",
        c.fraction(),
        c.compared,
        lc.fraction(),
        wrong.fraction()
    );
    assert!(
        c.compared > 20_000 && c.fraction() >= 0.97 && c.fraction() > lc.fraction() - 0.01,
        "{} of {} (level {})",
        c.fraction(),
        c.compared,
        lc.fraction()
    );
    assert!(wrong.fraction() < 0.5, "the poses carry the tilt: {}", wrong.fraction());
    let turn = summary.tilt.rotation();
    for k in [0, 7] {
        let (l, t) = (level.load(k).expect("level"), tilted.load(k).expect("tilted"));
        let (wl, wt) = (
            l.world_from_cam.expect("level pose"),
            t.world_from_cam.expect("tilted pose"),
        );
        assert!(
            (wl.translation.vector - wt.translation.vector).norm() < 1e-6,
            "same centre"
        );
        let want = wl.rotation.to_rotation_matrix() * turn;
        assert!(
            (want.matrix() - wt.rotation.to_rotation_matrix().matrix()).norm() < 1e-6,
            "frame {k}: the level pose turned by the tilt"
        );
    }
    assert_ne!(
        std::fs::read(level_dir.join("rgb/0001.png")).expect("frame"),
        std::fs::read(tilted_dir.join("rgb/0001.png")).expect("frame")
    );
    std::fs::remove_dir_all(&level_dir).ok();
    std::fs::remove_dir_all(&tilted_dir).ok();
}

#[test]
fn moving_object_masks_are_where_reprojection_fails() {
    // Outside the masks, reprojection holds to the static-scene level less the moving objects'
    // occlusion boundaries, which weigh more the more of the frame an object fills.
    for (seed, scenario, static_level) in [
        (5, Scenario::MovingObjects, 0.985),
        (6, Scenario::LargeMovingObject, 0.97),
    ] {
        let dir = tmp_dir(&format!("moving{seed}"));
        let seq = generate(&dir, seed, scenario, 10);
        let a = seq.load(0).expect("0");
        let b = seq.load(6).expect("6");
        assert!(
            a.moving_mask.as_ref().expect("mask").iter().any(|&m| m),
            "the mask marks the moving objects"
        );
        // Outside the masks the scene is static and reprojects as well as a static scene.
        let masked = reprojection_check(&a, &b, 0.01, 1).expect("poses");
        // Without the masks it fails on the moving objects.
        let (mut a2, mut b2) = (a.clone(), b.clone());
        a2.moving_mask = None;
        b2.moving_mask = None;
        let unmasked = reprojection_check(&a2, &b2, 0.01, 1).expect("poses");
        let extra_failures =
            (unmasked.compared - unmasked.agreeing) as i64 - (masked.compared - masked.agreeing) as i64;
        eprintln!(
            "{}: masked {:.3} % of {}, unmasked {:.3} % of {} ({} more failures)",
            scenario.name(),
            100.0 * masked.fraction(),
            masked.compared,
            100.0 * unmasked.fraction(),
            unmasked.compared,
            extra_failures
        );
        assert!(masked.fraction() >= static_level, "{}", masked.fraction());
        // The pixels the masks remove are the ones that fail (all but those on faces moving
        // within their own plane, which keep their depth).
        let mask_pixels = unmasked.compared - masked.compared;
        assert!(mask_pixels > 200, "{mask_pixels}");
        assert!(
            extra_failures as f64 >= 0.75 * mask_pixels as f64,
            "{extra_failures} of {mask_pixels}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("dir") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).expect("prefix").display().to_string(),
                    std::fs::read(&p).expect("read"),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn same_seed_gives_byte_identical_files_and_output_is_never_clobbered() {
    let (a, b) = (tmp_dir("det-a"), tmp_dir("det-b"));
    let options = SynthOptions {
        seed: 42,
        frames: 4,
        ..Default::default()
    };
    write_sequence(&a, &options, &[]).expect("a");
    write_sequence(&b, &options, &[]).expect("b");
    let (fa, fb) = (files(&a), files(&b));
    assert!(fa.len() >= 10);
    assert_eq!(fa, fb);
    let other = SynthOptions {
        seed: 43,
        ..options.clone()
    };
    assert!(matches!(
        write_sequence(&a, &other, &[]),
        Err(depthmine_synth::SynthError::OutputExists(_))
    ));
    std::fs::remove_dir_all(&a).ok();
    std::fs::remove_dir_all(&b).ok();
}
