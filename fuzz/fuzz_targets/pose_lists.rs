//! Pose files: TUM pose lines, a TUM trajectory and a 7-Scenes/3DMatch 4×4 matrix; each gives
//! finite rigid transforms or an error, and never loops (a reflection used to hang).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let finite = |p: &nalgebra::Isometry3<f64>| p.translation.vector.iter().all(|v| v.is_finite());
    if let Ok(poses) = depthmine_groundtruth::parse_pose_lines(text) {
        assert!(poses.iter().all(finite));
    }
    if let Ok(poses) = depthmine_groundtruth::parse_trajectory(text) {
        assert!(poses.iter().all(|(_, p)| finite(p)));
    }
    if let Ok(p) = depthmine_groundtruth::parse_pose_matrix(text) {
        assert!(finite(&p));
        assert!((p.rotation.norm() - 1.0).abs() < 1e-6);
    }
});
