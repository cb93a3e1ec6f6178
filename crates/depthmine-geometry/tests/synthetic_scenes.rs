//! Accuracy of the two-view engine on seeded synthetic scenes with known K, R, t.

use depthmine_geometry::synthetic::{Motion, SceneOptions, SyntheticScene};
use depthmine_geometry::{
    angle_between_rad, reconstruct_two_view, rotation_angle_between_rad, OutlierPolicy, Rejection, TwoViewError,
    TwoViewOptions,
};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn scene(motion: Motion, noise_px: f64, outlier_ratio: f64, hfov_deg: f64, seed: u64) -> SyntheticScene {
    SyntheticScene::generate(SceneOptions {
        motion,
        noise_px,
        outlier_ratio,
        hfov_deg,
        seed,
        ..Default::default()
    })
}

#[test]
fn exact_general_motion_is_recovered_exactly() {
    for seed in 0..20 {
        let s = scene(Motion::General, 0.0, 0.0, 30.0 + 3.5 * seed as f64, seed);
        let r =
            reconstruct_two_view(&s.matches, s.options.size, &TwoViewOptions::default().with_seed(seed)).expect("ok");
        let rot_deg = rotation_angle_between_rad(&r.cam2_from_cam1.rotation, &s.cam2_from_cam1.rotation).to_degrees();
        let t_deg = angle_between_rad(&r.cam2_from_cam1.translation, &s.cam2_from_cam1.translation).to_degrees();
        let focal_err = (r.focal_px / s.focal_px - 1.0).abs();
        assert!(rot_deg < 0.01, "seed {seed}: rotation error {rot_deg}°");
        assert!(t_deg < 0.01, "seed {seed}: translation error {t_deg}°");
        assert!(focal_err < 1e-3, "seed {seed}: focal error {focal_err}");
        assert!(r.focal_observability.observable, "seed {seed}");
        assert_eq!(
            r.inliers.len(),
            s.matches.len(),
            "seed {seed}: all exact matches are inliers"
        );
        assert!(r.mean_reproj_error_px < 1e-3);
        assert!((r.cam2_from_cam1.translation.norm() - 1.0).abs() < 1e-12);
        // Reconstructed depths are GT depths up to the (unknown) scale of the baseline.
        let scale = s.depth_in_cam1[r.points[0].match_index] / r.points[0].depth_in_cam1;
        for p in &r.points {
            assert!((p.depth_in_cam1 * scale / s.depth_in_cam1[p.match_index] - 1.0).abs() < 1e-4);
            assert!((p.depth_in_cam2 * scale / s.depth_in_cam2[p.match_index] - 1.0).abs() < 1e-4);
        }
    }
}

#[test]
fn noisy_general_motion_with_outliers_meets_accuracy_targets() {
    let mut rot = Vec::new();
    let mut focal = Vec::new();
    for seed in 0..100u64 {
        let hfov = 40.0 + 50.0 * (seed as f64 / 99.0);
        let s = scene(Motion::General, 0.5, 0.3, hfov, 1000 + seed);
        let r =
            reconstruct_two_view(&s.matches, s.options.size, &TwoViewOptions::default().with_seed(seed)).expect("ok");
        rot.push(rotation_angle_between_rad(&r.cam2_from_cam1.rotation, &s.cam2_from_cam1.rotation).to_degrees());
        focal.push((r.focal_px / s.focal_px - 1.0).abs());
    }
    let (rot_med, focal_med) = (median(rot), median(focal));
    assert!(rot_med < 0.5, "median rotation error {rot_med}°");
    assert!(focal_med < 0.05, "median focal error {focal_med}");
}

/// Median rotation (degrees) and relative focal errors at `noise_px` and 30 % outliers, 24 scenes.
fn errors_at(options: &TwoViewOptions, noise_px: f64) -> (f64, f64) {
    let (mut rot, mut focal) = (Vec::new(), Vec::new());
    for seed in 0..24u64 {
        let s = scene(Motion::General, noise_px, 0.3, 40.0 + 2.0 * seed as f64, 2000 + seed);
        let r = reconstruct_two_view(&s.matches, s.options.size, &options.with_seed(seed)).expect("ok");
        rot.push(rotation_angle_between_rad(&r.cam2_from_cam1.rotation, &s.cam2_from_cam1.rotation).to_degrees());
        focal.push((r.focal_px / s.focal_px - 1.0).abs());
    }
    (median(rot), median(focal))
}

#[test]
fn the_graded_final_fit_beats_the_truncated_one_when_noise_reaches_the_threshold() {
    // F's fit alone: the search reads pose and focal off it (the refinement would hide it).
    let graded = TwoViewOptions::search_only();
    let mut truncated = graded;
    truncated.fundamental.final_band = 0.0;
    // 1 px: noise as large as the threshold.
    let (rot_g, focal_g) = errors_at(&graded, 1.0);
    let (rot_t, focal_t) = errors_at(&truncated, 1.0);
    assert!(rot_g < rot_t, "rotation: graded {rot_g}° vs truncated {rot_t}°");
    assert!(focal_g < focal_t, "focal: graded {focal_g} vs truncated {focal_t}");
}

#[test]
fn refining_focal_and_pose_beats_the_search_alone_under_noise() {
    let refined = TwoViewOptions::default();
    let search_only = TwoViewOptions::search_only();
    for noise_px in [0.5, 1.0] {
        let (rot_r, focal_r) = errors_at(&refined, noise_px);
        let (rot_s, focal_s) = errors_at(&search_only, noise_px);
        assert!(
            rot_r < rot_s,
            "{noise_px} px: rotation refined {rot_r}° vs search {rot_s}°"
        );
        assert!(
            focal_r < focal_s,
            "{noise_px} px: focal refined {focal_r} vs search {focal_s}"
        );
    }
}

#[test]
fn sideways_translation_and_pure_rotation_do_not_observe_focal() {
    for seed in 0..20u64 {
        for motion in [Motion::Sideways, Motion::NearPureRotation] {
            for noise in [0.0, 0.5] {
                let s = scene(motion, noise, 0.0, 60.0, seed);
                let r = reconstruct_two_view(&s.matches, s.options.size, &TwoViewOptions::default().with_seed(seed))
                    .expect("ok");
                assert!(
                    !r.focal_observability.observable,
                    "{} noise {noise} seed {seed}: {:?}",
                    motion.name(),
                    r.focal_observability
                );
            }
        }
        // A flat curve still yields the right motion: sideways translation is recovered.
        let s = scene(Motion::Sideways, 0.5, 0.3, 60.0, seed);
        let r =
            reconstruct_two_view(&s.matches, s.options.size, &TwoViewOptions::default().with_seed(seed)).expect("ok");
        let t_deg = angle_between_rad(&r.cam2_from_cam1.translation, &s.cam2_from_cam1.translation).to_degrees();
        assert!(t_deg < 2.0, "seed {seed}: sideways translation off by {t_deg}°");
    }
}

#[test]
fn subset_policy_never_keeps_an_outlier_at_zero_noise() {
    // Not for (near-)pure rotation: there the inliers fix only a homography, F is any member of
    // a two-parameter family, and an outlier on the chosen member's epipolar line is
    // indistinguishable from an inlier. That case must be ranked low by QANet instead.
    for seed in 0..30u64 {
        for motion in [Motion::General, Motion::Forward, Motion::Sideways] {
            let s = scene(motion, 0.0, 0.4, 55.0, seed);
            let r = reconstruct_two_view(&s.matches, s.options.size, &TwoViewOptions::default().with_seed(seed))
                .expect("ok");
            let leaked = r.inliers.iter().filter(|&&i| s.is_outlier[i]).count();
            assert_eq!(leaked, 0, "{} seed {seed}", motion.name());
            let inliers_total = s.is_outlier.iter().filter(|o| !**o).count();
            assert!(
                r.inliers.len() as f64 >= 0.99 * inliers_total as f64,
                "{} seed {seed}: recall",
                motion.name()
            );
        }
    }
}

#[test]
fn subset_inlier_set_is_a_fixed_point() {
    use depthmine_geometry::fundamental::{eight_point, sampson_distance};
    for seed in 0..10u64 {
        let s = scene(Motion::General, 0.8, 0.3, 60.0, seed);
        let r =
            reconstruct_two_view(&s.matches, s.options.size, &TwoViewOptions::default().with_seed(seed)).expect("ok");
        // Exactly the matches within the threshold of the returned F: zero outliers, none left out.
        for (i, m) in s.matches.iter().enumerate() {
            let within = sampson_distance(&r.fundamental, &m.point_in_image1, &m.point_in_image2) < 1.0;
            assert_eq!(within, r.inliers.binary_search(&i).is_ok(), "seed {seed}, match {i}");
        }
        for p in &r.points {
            assert!(
                (p.sampson_px
                    - sampson_distance(
                        &r.fundamental,
                        &s.matches[p.match_index].point_in_image1,
                        &s.matches[p.match_index].point_in_image2
                    ))
                .abs()
                    < 1e-12
            );
        }
        // Sanity of the 8-point solver on the kept set: it explains them too.
        let p1: Vec<_> = r.inliers.iter().map(|&i| s.matches[i].point_in_image1).collect();
        let p2: Vec<_> = r.inliers.iter().map(|&i| s.matches[i].point_in_image2).collect();
        let f = eight_point(&p1, &p2).expect("f");
        let median_d = median(p1.iter().zip(&p2).map(|(a, b)| sampson_distance(&f, a, b)).collect());
        assert!(median_d < 1.0);
    }
}

#[test]
fn strict_policy_rejects_any_outlier_and_accepts_clean_sets() {
    let strict = TwoViewOptions {
        fundamental: depthmine_geometry::FundamentalOptions {
            outlier_policy: OutlierPolicy::Strict,
            ..Default::default()
        },
        ..Default::default()
    };
    let dirty = scene(Motion::General, 0.0, 0.1, 60.0, 5);
    match reconstruct_two_view(&dirty.matches, dirty.options.size, &strict) {
        Err(TwoViewError::Rejected(Rejection::OutliersPresent { outliers, total })) => {
            assert_eq!(total, dirty.matches.len());
            assert_eq!(outliers, dirty.is_outlier.iter().filter(|o| **o).count());
        }
        other => panic!("expected OutliersPresent, got {other:?}"),
    }
    let clean = scene(Motion::General, 0.0, 0.0, 60.0, 5);
    let r = reconstruct_two_view(&clean.matches, clean.options.size, &strict).expect("clean set passes");
    assert_eq!(r.inliers.len(), clean.matches.len());
}

#[test]
fn result_is_invariant_to_match_order_and_deterministic() {
    let s = scene(Motion::General, 0.5, 0.3, 60.0, 42);
    let opts = TwoViewOptions::default().with_seed(7);
    let a = reconstruct_two_view(&s.matches, s.options.size, &opts).expect("ok");
    let b = reconstruct_two_view(&s.matches, s.options.size, &opts).expect("ok");
    assert_eq!(a.points, b.points);
    // Reverse and rotate the order.
    let n = s.matches.len();
    let perm: Vec<usize> = (0..n).map(|k| (n - 1 - k + 37) % n).collect();
    let permuted: Vec<_> = perm.iter().map(|&i| s.matches[i]).collect();
    let c = reconstruct_two_view(&permuted, s.options.size, &opts).expect("ok");
    let mapped: Vec<usize> = {
        let mut v: Vec<usize> = c.inliers.iter().map(|&i| perm[i]).collect();
        v.sort_unstable();
        v
    };
    assert_eq!(mapped, a.inliers);
    assert_eq!(c.focal_px, a.focal_px);
    assert_eq!(c.cam2_from_cam1, a.cam2_from_cam1);
    for p in &c.points {
        let q = a
            .points
            .iter()
            .find(|q| q.match_index == perm[p.match_index])
            .expect("same point");
        assert_eq!(p.point_in_cam1, q.point_in_cam1);
    }
}

#[test]
fn too_few_matches_and_bad_input_are_typed_errors() {
    let s = scene(Motion::General, 0.0, 0.0, 60.0, 1);
    let opts = TwoViewOptions::default();
    assert!(matches!(
        reconstruct_two_view(&s.matches[..7], s.options.size, &opts),
        Err(TwoViewError::Rejected(Rejection::TooFewMatches {
            found: 7,
            required: 8
        }))
    ));
    assert!(matches!(
        reconstruct_two_view(&s.matches, depthmine_geometry::ImageSize::new(0, 480), &opts),
        Err(TwoViewError::Input(depthmine_geometry::InputError::EmptyImage { .. }))
    ));
    let mut bad = s.matches.clone();
    bad[3].point_in_image2.x = f64::NAN;
    assert!(matches!(
        reconstruct_two_view(&bad, s.options.size, &opts),
        Err(TwoViewError::Input(depthmine_geometry::InputError::NonFinite {
            index: 3
        }))
    ));
    // Pure noise: no geometry to find, but never a panic.
    let noise = scene(Motion::General, 0.0, 0.99, 60.0, 2);
    let _ = reconstruct_two_view(&noise.matches, noise.options.size, &opts);
    // Identical points everywhere: degenerate, must not panic.
    let same = vec![s.matches[0]; 50];
    assert!(reconstruct_two_view(&same, s.options.size, &opts).is_err());
}
