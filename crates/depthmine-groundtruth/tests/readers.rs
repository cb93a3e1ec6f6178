//! The RGB-D readers: real sets from shared/data must load with the right depth scale and
//! pose convention (depth reprojected from frame i into frame j agrees with frame j's), and
//! the other layouts are read from small files written here in their formats.

use std::path::{Path, PathBuf};

use depthmine_groundtruth::*;
use image::{ImageBuffer, Luma, Rgb};

fn data_dir() -> Option<PathBuf> {
    let dir = locate_shared_data(Path::new(env!("CARGO_MANIFEST_DIR")));
    if dir.is_none() {
        eprintln!("skipping: shared/data not found (set DEPTHMINE_SHARED_DATA)");
    }
    dir
}

fn tmp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("depthmine-gt-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("tmp dir");
    dir
}

#[test]
fn real_rgbd_sets_reproject_consistently() {
    let Some(data) = data_dir() else { return };
    let nyu = SimpleSequence::open(
        &data.join("rgbd/nyu_kinect_5"),
        PinholeIntrinsics::new(518.0, 519.0, 325.5, 253.5),
        0.001,
    )
    .expect("nyu");
    let icl = SimpleSequence::open(
        &data.join("rgbd/icl_nuim_5"),
        PinholeIntrinsics::new(481.2, -480.0, 319.5, 239.5),
        1.0 / 5000.0,
    )
    .expect("icl");
    // NYU frame 1's GT pose disagrees with its neighbours (1->2 and 1->3 agree on only ~69 %
    // of pixels, with a systematic +2 % depth bias, while 2->3 agrees on 92 %), so the check
    // runs on the consistent pairs; 1->2 is printed for the record.
    let pairs = [
        ("nyu_kinect_5", &nyu, 2, 3),
        ("nyu_kinect_5", &nyu, 3, 4),
        ("nyu_kinect_5", &nyu, 4, 5),
        ("icl_nuim_5", &icl, 1, 2),
    ];
    for (name, seq, i, j) in pairs {
        let (a, b) = (seq.load(i).expect("frame i"), seq.load(j).expect("frame j"));
        let check = reprojection_check(&a, &b, 0.05, 2).expect("poses");
        eprintln!(
            "{name} {i}->{j}: {} of {} pixels within 5 % ({:.1} %)",
            check.agreeing,
            check.compared,
            100.0 * check.fraction()
        );
        assert!(check.compared > 10_000);
        assert!(check.fraction() >= 0.90, "{name} {i}->{j}: {:.3}", check.fraction());
    }
    let (a, b) = (nyu.load(1).expect("1"), nyu.load(2).expect("2"));
    eprintln!(
        "nyu_kinect_5 1->2: {:.1} % (inconsistent GT, not asserted)",
        100.0 * reprojection_check(&a, &b, 0.05, 2).expect("poses").fraction()
    );
    // A wrong convention fails the same check: inverted poses, a wrong depth unit, fy's sign.
    let (a, mut b) = (nyu.load(2).expect("2"), nyu.load(3).expect("3"));
    let (mut a_inv, b_orig) = (a.clone(), b.clone());
    b.world_from_cam = b.world_from_cam.map(|p| p.inverse());
    a_inv.world_from_cam = a_inv.world_from_cam.map(|p| p.inverse());
    assert!(reprojection_check(&a_inv, &b, 0.05, 2).expect("poses").fraction() < 0.5);
    let nyu_wrong_unit =
        SimpleSequence::open(&data.join("rgbd/nyu_kinect_5"), nyu.intrinsics, 1.0 / 5000.0).expect("nyu");
    let (a2, b2) = (nyu_wrong_unit.load(2).expect("2"), nyu_wrong_unit.load(3).expect("3"));
    assert!(reprojection_check(&a2, &b2, 0.05, 2).expect("poses").fraction() < 0.5);
    let _ = (a, b_orig);
    let icl_flipped = SimpleSequence::open(
        &data.join("rgbd/icl_nuim_5"),
        PinholeIntrinsics::new(481.2, 480.0, 319.5, 239.5),
        1.0 / 5000.0,
    )
    .expect("icl");
    let (a3, b3) = (icl_flipped.load(1).expect("1"), icl_flipped.load(2).expect("2"));
    assert!(reprojection_check(&a3, &b3, 0.05, 2).expect("poses").fraction() < 0.5);
}

/// `rgbd/tum_fr1_desk_9` is 9 frames of a 600-frame sequence with the full `rgb.txt`,
/// `depth.txt` and trajectory: the reader must take `associate.txt` and the frames present,
/// and the poses it associates must move each frame's depth onto its neighbour's.
#[test]
fn a_partial_tum_copy_reads_its_associated_frames() {
    let Some(data) = data_dir() else { return };
    let root = data.join("rgbd/tum_fr1_desk_9");
    let fr1 = PinholeIntrinsics::new(517.3, 516.5, 318.6, 255.3);
    let seq = TumSequence::open(&root, Some(fr1)).expect("tum fr1/desk");
    assert_eq!(
        seq.frame_ids().len(),
        9,
        "the nine associated frames, not the 600 listed"
    );
    for i in 0..8u32 {
        let (a, b) = (seq.load(i).expect("frame"), seq.load(i + 1).expect("frame"));
        assert!(a.world_from_cam.is_some(), "frame {i} has a GT pose");
        let check = reprojection_check(&a, &b, 0.05, 2).expect("poses");
        eprintln!(
            "tum_fr1_desk_9 {i}->{}: {:.1} % of {} pixels within 5 %",
            i + 1,
            100.0 * check.fraction(),
            check.compared
        );
        assert!(check.compared > 10_000);
        assert!(check.fraction() > 0.8, "{i}->{}: {:.3}", i + 1, check.fraction());
    }
}

/// The two-frame layouts of `rgbd/tum_pairs_2/case_N` (with poses, K in the parent's
/// `kinect_params.txt`) and `rgbd/tum_fr2_pair` (no poses).
#[test]
fn two_frame_folders_read_with_and_without_poses() {
    let Some(data) = data_dir() else { return };
    let case = PairSequence::open(&data.join("rgbd/tum_pairs_2/case_1"), None).expect("tum pair");
    assert_eq!(
        case.intrinsics,
        PinholeIntrinsics::new(525.0, 525.0, 319.5, 239.5),
        "from kinect_params.txt"
    );
    assert_eq!(case.frame_ids(), vec![1, 2]);
    let (a, b) = (case.load(1).expect("prev"), case.load(2).expect("curr"));
    let check = reprojection_check(&a, &b, 0.05, 2).expect("both frames have poses");
    eprintln!(
        "tum_pairs_2/case_1: {:.1} % of {} pixels within 5 %",
        100.0 * check.fraction(),
        check.compared
    );
    assert!(
        check.compared > 10_000 && check.fraction() > 0.8,
        "{:.3}",
        check.fraction()
    );
    let mut b_inv = b.clone();
    b_inv.world_from_cam = b.world_from_cam.map(|p| p.inverse());
    assert!(reprojection_check(&a, &b_inv, 0.05, 2).expect("poses").fraction() < 0.5);
    let fr2 = PairSequence::open(
        &data.join("rgbd/tum_fr2_pair"),
        Some(PinholeIntrinsics::new(520.9, 521.0, 325.1, 249.7)),
    )
    .expect("fr2 pair");
    let f = fr2.load(2).expect("frame 2");
    assert!(f.world_from_cam.is_none(), "no poses in this folder");
    assert!(
        f.depth.depth_m.iter().any(|d| d.is_finite() && *d > 0.3 && *d < 10.0),
        "depth in metres"
    );
    assert!(fr2.load(3).is_err());
    assert!(
        PairSequence::open(&data.join("rgbd/tum_fr2_pair"), None).is_err(),
        "no intrinsics anywhere"
    );
}

#[test]
fn middlebury_depth_follows_the_calibration() {
    let Some(data) = data_dir() else { return };
    let seq = MiddleburySequence::open(&data.join("stereo/motorcycle")).expect("motorcycle");
    let calib = seq.calib.expect("calib.txt");
    assert_eq!(calib.cam0.fx, 994.978);
    let f = seq.load(0).expect("frame 0");
    let disp = read_pfm(&data.join("stereo/motorcycle/disp0.pfm")).expect("pfm");
    let (x, y) = (0..disp.width)
        .map(|x| (x, 250))
        .find(|&(x, y)| disp.get(x, y, 0).is_finite())
        .expect("a known disparity");
    let d = f64::from(disp.get(x, y, 0));
    let z = f64::from(f.depth.depth_m[y * f.depth.width + x]);
    assert!((z - 0.193001 * 994.978 / (d + 31.086)).abs() < 1e-4, "{z}");
    assert!(z > 1.0 && z < 5.0, "motorcycle depth {z} m");
    let cones = MiddleburySequence::open(&data.join("stereo/cones")).expect("cones");
    assert_eq!(cones.frame_ids(), vec![0, 1]);
    if let Err(e) = cones.load(1) {
        panic!("cones frame 1: {e}");
    }
}

fn write_depth(path: &Path, w: u32, h: u32, value: u16) {
    ImageBuffer::<Luma<u16>, Vec<u16>>::from_pixel(w, h, Luma([value]))
        .save(path)
        .expect("depth png");
}

fn write_color(path: &Path, w: u32, h: u32) {
    ImageBuffer::<Rgb<u8>, Vec<u8>>::from_pixel(w, h, Rgb([10, 20, 30]))
        .save(path)
        .expect("color png");
}

#[test]
fn tum_layout_associates_by_timestamp() {
    let dir = tmp_dir("tum");
    std::fs::create_dir_all(dir.join("rgb")).expect("dir");
    std::fs::create_dir_all(dir.join("depth")).expect("dir");
    for (i, t) in [(0, "1.000000"), (1, "1.033333")] {
        write_color(&dir.join(format!("rgb/{t}.png")), 32, 24);
        write_depth(&dir.join(format!("depth/{t}.png")), 32, 24, 5000 * (i + 1));
    }
    std::fs::write(
        dir.join("rgb.txt"),
        "# timestamp filename\n1.000000 rgb/1.000000.png\n1.033333 rgb/1.033333.png\n",
    )
    .expect("w");
    std::fs::write(
        dir.join("depth.txt"),
        "1.005000 depth/1.000000.png\n1.030000 depth/1.033333.png\n",
    )
    .expect("w");
    std::fs::write(
        dir.join("groundtruth.txt"),
        "1.0 0 0 0 0 0 0 1\n1.0333 0.5 0 0 0 0 0 1\n",
    )
    .expect("w");
    std::fs::write(dir.join("intrinsics.txt"), "30 30 15.5 11.5\n").expect("w");
    let seq = TumSequence::open(&dir, None).expect("tum");
    assert_eq!(seq.frame_ids(), vec![0, 1]);
    let f1 = seq.load(1).expect("frame 1");
    assert!((f1.depth.depth_m[0] - 2.0).abs() < 1e-6, "depth/5000");
    assert!((f1.world_from_cam.expect("pose").translation.x - 0.5).abs() < 1e-12);
    assert_eq!(f1.intrinsics.fx, 30.0);
    // Mismatched sizes and unreadable depth name the file.
    write_depth(&dir.join("depth/1.033333.png"), 16, 24, 1);
    let err = seq.load(1).expect_err("size mismatch").to_string();
    assert!(err.contains("1.033333.png") && err.contains("32×24"), "{err}");
    std::fs::write(dir.join("depth/1.000000.png"), b"garbage").expect("w");
    assert!(seq
        .load(0)
        .expect_err("garbage depth")
        .to_string()
        .contains("1.000000.png"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn seven_scenes_layout_reads_millimetres_and_4x4_poses() {
    let dir = tmp_dir("7scenes");
    for i in 0..2u32 {
        write_color(&dir.join(format!("frame-{i:06}.color.png")), 20, 16);
        write_depth(
            &dir.join(format!("frame-{i:06}.depth.png")),
            20,
            16,
            if i == 0 { 1500 } else { 65535 },
        );
        std::fs::write(
            dir.join(format!("frame-{i:06}.pose.txt")),
            format!("1 0 0 {i}\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"),
        )
        .expect("w");
    }
    let seq = SevenScenesSequence::open(&dir).expect("7scenes");
    assert_eq!(seq.frame_ids(), vec![0, 1]);
    assert_eq!(seq.intrinsics.fx, 585.0);
    let f0 = seq.load(0).expect("0");
    assert!((f0.depth.depth_m[5] - 1.5).abs() < 1e-6);
    let f1 = seq.load(1).expect("1");
    assert!(f1.depth.depth_m[0].is_nan(), "65535 is invalid");
    assert_eq!(f1.world_from_cam.expect("pose").translation.x, 1.0);
    std::fs::remove_file(dir.join("frame-000001.pose.txt")).expect("rm");
    assert!(seq
        .load(1)
        .expect_err("missing pose")
        .to_string()
        .contains("frame-000001.pose.txt"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn flyingthings_layout_converts_blender_cameras() {
    let dir = tmp_dir("ft3d");
    std::fs::create_dir_all(dir.join("left")).expect("dir");
    std::fs::create_dir_all(dir.join("disparity")).expect("dir");
    // Identity Blender camera: looks down −z with y up; ours must look down +z with y down.
    std::fs::write(
        dir.join("camera_data.txt"),
        "Frame 6\nL 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\nR 1 0 0 1 0 1 0 0 0 0 1 0 0 0 0 1\n\n",
    )
    .expect("w");
    write_color(&dir.join("left/0006.png"), 8, 6);
    write_pfm(
        &dir.join("disparity/0006.pfm"),
        &PfmImage {
            width: 8,
            height: 6,
            channels: 1,
            data: vec![105.0; 48],
        },
    )
    .expect("pfm");
    let seq = FlyingThingsSequence::open(&dir).expect("ft3d");
    let f = seq.load(6).expect("frame 6");
    assert!((f.depth.depth_m[0] - 10.0).abs() < 1e-5, "1050·1/105");
    let r = f.world_from_cam.expect("pose").rotation.to_rotation_matrix();
    assert!((r.matrix()[(1, 1)] + 1.0).abs() < 1e-12 && (r.matrix()[(2, 2)] + 1.0).abs() < 1e-12);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn empty_or_missing_folders_are_clear_errors() {
    let dir = tmp_dir("empty");
    std::fs::create_dir_all(dir.join("color")).expect("dir");
    std::fs::write(dir.join("pose.txt"), "").expect("w");
    let err = SimpleSequence::open(&dir, PinholeIntrinsics::new(1.0, 1.0, 0.0, 0.0), 0.001)
        .expect_err("empty")
        .to_string();
    assert!(err.contains("no numbered frames"), "{err}");
    assert!(SevenScenesSequence::open(&dir)
        .expect_err("empty")
        .to_string()
        .contains("no frame-"));
    assert!(TumSequence::open(&dir.join("nope"), None).is_err());
    assert!(MiddleburySequence::open(&dir)
        .expect_err("missing")
        .to_string()
        .contains("im0.png"));
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue #12, findings 6 and 8: a reflection as a 7-Scenes pose looped for ever in
/// `Rotation3::from_matrix`; unparsable tokens in TUM and FlyingThings pose lists were dropped
/// (shifting the pose) instead of refused.
#[test]
fn reflections_and_unparsable_pose_tokens_are_errors() {
    let dir = tmp_dir("badposes");
    write_color(&dir.join("frame-000000.color.png"), 20, 16);
    write_depth(&dir.join("frame-000000.depth.png"), 20, 16, 1000);
    std::fs::write(
        dir.join("frame-000000.pose.txt"),
        "1 0 0 0\n0 1 0 0\n0 0 -1 0\n0 0 0 1\n",
    )
    .expect("w");
    let seq = SevenScenesSequence::open(&dir).expect("7scenes");
    let err = seq.load(0).expect_err("reflection").to_string();
    assert!(err.contains("pose.txt") && err.contains("reflection"), "{err}");

    let tum = tmp_dir("badtum");
    std::fs::create_dir_all(tum.join("rgb")).expect("dir");
    std::fs::create_dir_all(tum.join("depth")).expect("dir");
    write_color(&tum.join("rgb/1.0.png"), 8, 6);
    write_depth(&tum.join("depth/1.0.png"), 8, 6, 5000);
    std::fs::write(tum.join("rgb.txt"), "1.0 rgb/1.0.png\n").expect("w");
    std::fs::write(tum.join("depth.txt"), "1.0 depth/1.0.png\n").expect("w");
    std::fs::write(tum.join("intrinsics.txt"), "30 30 3.5 2.5\n").expect("w");
    // "0.x" is not a number: 7 tokens remain after dropping it, so it used to load a wrong pose.
    std::fs::write(tum.join("groundtruth.txt"), "1.0 0.x 0 0 0 0 0 0 1\n").expect("w");
    let err = TumSequence::open(&tum, None).expect_err("bad token").to_string();
    assert!(err.contains("groundtruth.txt") && err.contains("0.x"), "{err}");

    let ft = tmp_dir("badft");
    std::fs::write(
        ft.join("camera_data.txt"),
        "Frame 6\nL 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 junk\n",
    )
    .expect("w");
    let err = FlyingThingsSequence::open(&ft).expect_err("bad token").to_string();
    assert!(err.contains("camera_data.txt") && err.contains("junk"), "{err}");
    for d in [dir, tum, ft] {
        std::fs::remove_dir_all(&d).ok();
    }
}

/// Issue #12: a PGM/PNG depth header that claims a huge size is an error before allocation.
#[test]
fn a_depth_image_header_that_lies_is_an_error() {
    let dir = tmp_dir("lying-pgm");
    let path = dir.join("depth.pgm");
    let mut bytes = b"P5\n60000 60000\n65535\n".to_vec();
    bytes.extend_from_slice(&[0u8; 100]);
    std::fs::write(&path, bytes).expect("w");
    let err = read_depth_u16(&path, 0.001, &[0]).expect_err("huge").to_string();
    assert!(err.contains("depth.pgm"), "{err}");
    let truncated = dir.join("small.pgm");
    std::fs::write(&truncated, b"P5\n4 4\n65535\n\x00\x01").expect("w");
    assert!(read_depth_u16(&truncated, 0.001, &[0]).is_err());
    std::fs::remove_dir_all(&dir).ok();
}
