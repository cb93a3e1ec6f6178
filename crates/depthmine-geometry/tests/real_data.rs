//! The two-view engine on correspondences made from real ground truth in
//! `shared/data`: NYU Kinect depth reprojected with the GT poses, and the
//! Middlebury Motorcycle disparity. Skips with a message when the data is absent.

use std::path::PathBuf;

use depthmine_geometry::{
    angle_between_rad, reconstruct_two_view, rotation_angle_between_rad, ImageSize, Match, TwoViewOptions,
};
use depthmine_groundtruth::{locate_shared_data, read_pfm, PinholeIntrinsics, RgbdSequence, SimpleSequence};
use nalgebra::{Point2, Point3, Vector3};

fn data_dir() -> Option<PathBuf> {
    let dir = locate_shared_data(std::path::Path::new(env!("CARGO_MANIFEST_DIR")));
    if dir.is_none() {
        eprintln!("skipping: shared/data not found (set DEPTHMINE_SHARED_DATA)");
    }
    dir
}

/// Every `step`-th pixel of frame i with valid depth, reprojected into frame j and kept where
/// frame j's own depth agrees within 5 % (visible, not occluded). With `centred`, both
/// observations are re-expressed in a virtual camera with square pixels and a centred
/// principal point (the model the engine assumes), so only the real geometry is tested.
fn gt_matches(
    seq: &SimpleSequence,
    i: u32,
    j: u32,
    step: usize,
    centred: bool,
) -> (Vec<Match>, ImageSize, nalgebra::Isometry3<f64>) {
    let fi = seq.load(i).expect("frame i");
    let fj = seq.load(j).expect("frame j");
    let cam_j_from_cam_i = fj.world_from_cam.expect("pose").inverse() * fi.world_from_cam.expect("pose");
    let k = &seq.intrinsics;
    let mut matches = Vec::new();
    for y in (0..fi.depth.height).step_by(step) {
        for x in (0..fi.depth.width).step_by(step) {
            let z = f64::from(fi.depth.depth_m[y * fi.depth.width + x]);
            if !z.is_finite() {
                continue;
            }
            let p1 = Point2::new(x as f64, y as f64);
            let in_j = cam_j_from_cam_i * Point3::from(k.unproject(&p1, z));
            if in_j.z <= 0.0 {
                continue;
            }
            let p2 = k.project(&Vector3::new(in_j.x, in_j.y, in_j.z));
            let zj = f64::from(fj.depth.at_nearest(p2.x, p2.y));
            if zj.is_finite() && (zj - in_j.z).abs() < 0.05 * in_j.z {
                let (q1, q2) = if centred {
                    let virt = PinholeIntrinsics::new(
                        k.fx,
                        k.fx,
                        (fi.depth.width as f64 - 1.0) / 2.0,
                        (fi.depth.height as f64 - 1.0) / 2.0,
                    );
                    (
                        virt.project(&k.unproject(&p1, 1.0)),
                        virt.project(&Vector3::new(in_j.x, in_j.y, in_j.z)),
                    )
                } else {
                    (p1, p2)
                };
                let inside = |p: &Point2<f64>| {
                    p.x >= 0.0
                        && p.y >= 0.0
                        && p.x <= fi.depth.width as f64 - 1.0
                        && p.y <= fi.depth.height as f64 - 1.0
                };
                if inside(&q1) && inside(&q2) {
                    matches.push(Match {
                        point_in_image1: q1,
                        point_in_image2: q2,
                    });
                }
            }
        }
    }
    (
        matches,
        ImageSize::new(fi.depth.width as u32, fi.depth.height as u32),
        cam_j_from_cam_i,
    )
}

#[test]
fn nyu_kinect_gt_correspondences_give_the_gt_rotation() {
    let Some(data) = data_dir() else { return };
    let seq = SimpleSequence::open(
        &data.join("rgbd/nyu_kinect_5"),
        PinholeIntrinsics::new(518.0, 519.0, 325.5, 253.5),
        0.001,
    )
    .expect("open nyu_kinect_5");
    for (i, j, centred) in [(1, 2, true), (2, 3, true), (3, 4, true), (1, 2, false), (2, 3, false)] {
        let (matches, size, gt) = gt_matches(&seq, i, j, 4, centred);
        assert!(matches.len() > 500, "{} matches", matches.len());
        let r = reconstruct_two_view(&matches, size, &TwoViewOptions::default()).expect("reconstruction");
        let gt_rotation = *gt.rotation.to_rotation_matrix().matrix();
        let rot_err = rotation_angle_between_rad(&r.cam2_from_cam1.rotation, &gt_rotation).to_degrees();
        let gt_t = gt.translation.vector;
        let t_err = angle_between_rad(&r.cam2_from_cam1.translation, &gt_t).to_degrees();
        eprintln!(
            "nyu {i}->{j} ({}): {} matches, {} inliers, rotation error {rot_err:.3}°, translation {t_err:.2}°, focal {:.1} px (fx 518), observable {}",
            if centred { "centred virtual camera" } else { "raw pixels" },
            matches.len(),
            r.inliers.len(),
            r.focal_px,
            r.focal_observability.observable
        );
        // Raw pixels carry the model error of assuming a centred principal point (NYU's is
        // (6, 14) px off) and fx = fy: allowed 2°; the engine itself must be within 1°.
        let bound = if centred { 1.0 } else { 2.0 };
        assert!(
            rot_err < bound,
            "frames {i}->{j} centred={centred}: rotation error {rot_err}°"
        );
    }
}

#[test]
fn motorcycle_disparity_is_a_rectified_pure_translation() {
    let Some(data) = data_dir() else { return };
    let disp = read_pfm(&data.join("stereo/motorcycle/disp0.pfm")).expect("disp0.pfm");
    let mut matches = Vec::new();
    for y in (0..disp.height).step_by(6) {
        for x in (0..disp.width).step_by(6) {
            let d = f64::from(disp.get(x, y, 0));
            if d.is_finite() && d > 0.0 && (x as f64 - d) >= 0.0 {
                matches.push(Match::new(x as f64, y as f64, x as f64 - d, y as f64));
            }
        }
    }
    assert!(matches.len() > 5000);
    let size = ImageSize::new(disp.width as u32, disp.height as u32);
    let r = reconstruct_two_view(&matches, size, &TwoViewOptions::default()).expect("reconstruction");
    // The right camera sits at +x in the left camera's frame, so cam2_from_cam1 translates by −x.
    let t_err = angle_between_rad(&r.cam2_from_cam1.translation, &Vector3::new(-1.0, 0.0, 0.0)).to_degrees();
    eprintln!(
        "motorcycle: {} matches, {} inliers, translation {t_err:.3}° from −x, rotation {:.3}°, observability {:?}",
        matches.len(),
        r.inliers.len(),
        rotation_angle_between_rad(&r.cam2_from_cam1.rotation, &nalgebra::Matrix3::identity()).to_degrees(),
        r.focal_observability
    );
    assert!(t_err < 2.0, "translation direction {t_err}° from the x axis");
    assert!(!r.focal_observability.observable);
    assert!(r.num_in_front as f64 > 0.95 * r.points.len() as f64);
}
