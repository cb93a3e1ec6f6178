//! Camera poses in the TUM convention: `tx ty tz qx qy qz qw`, camera-to-world, metres.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Quaternion, Rotation3, Translation3, UnitQuaternion};

use crate::error::GroundTruthError;

/// `world_from_cam` from the seven numbers of one TUM pose line (the quaternion is normalised).
pub fn world_from_cam_from_tum_line(values: &[f64; 7]) -> Option<Isometry3<f64>> {
    let [tx, ty, tz, qx, qy, qz, qw] = *values;
    let q = Quaternion::new(qw, qx, qy, qz);
    if !values.iter().all(|v| v.is_finite()) || q.norm() < 1e-9 {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::new(tx, ty, tz),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// How far a pose file's 3×3 block may be from a rotation (max |RᵀR − I|) before it is refused.
const MAX_ORTHONORMALITY_ERROR: f64 = 0.05;

/// Why a pose (a line, a matrix, a rotation block) could not be read; the message says what
/// is wrong, the caller adds the file.
pub type PoseParseError = depthmine_dataset::ParseError;

/// The rotation nearest to a 3×3 block read from a pose file, or why it is none: not finite,
/// a reflection (determinant ≤ 0, e.g. `diag(1, 1, −1)`), or far from orthonormal.
/// (nalgebra's `Rotation3::from_matrix` iterates without bound and never ends on a reflection.)
pub fn rotation_from_matrix(r: &Matrix3<f64>) -> Result<UnitQuaternion<f64>, PoseParseError> {
    if !r.iter().all(|v| v.is_finite()) {
        return Err("rotation has non-finite entries".into());
    }
    let det = r.determinant();
    if det <= 0.0 {
        return Err(PoseParseError::from(format!(
            "rotation block has determinant {det:.3} (a reflection, not a rotation)"
        )));
    }
    let off = (r.transpose() * r - Matrix3::identity()).amax();
    if off > MAX_ORTHONORMALITY_ERROR {
        return Err(PoseParseError::from(format!(
            "rotation block is not orthonormal (|RᵀR − I| = {off:.3})"
        )));
    }
    // Bounded iterations: the block is near a rotation, so this converges in a few steps.
    let rot = Rotation3::from_matrix_eps(r, 1e-12, 100, Rotation3::identity());
    Ok(UnitQuaternion::from_rotation_matrix(&rot))
}

/// Reads a pose file with one `tx ty tz qx qy qz qw` line per frame (blank and `#` lines skipped).
pub fn read_pose_lines(path: &Path) -> Result<Vec<Isometry3<f64>>, GroundTruthError> {
    let text = std::fs::read_to_string(path).map_err(|e| GroundTruthError::io(path, e))?;
    parse_pose_lines(&text).map_err(|m| GroundTruthError::format(path, m))
}

/// [`read_pose_lines`] on text; the error names the line.
pub fn parse_pose_lines(text: &str) -> Result<Vec<Isometry3<f64>>, PoseParseError> {
    let mut poses = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let values: Vec<f64> = line
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|_| format!("line {}: not a list of numbers", n + 1))?;
        let arr: [f64; 7] = values
            .try_into()
            .map_err(|v: Vec<f64>| format!("line {}: {} numbers, 7 expected", n + 1, v.len()))?;
        let pose = world_from_cam_from_tum_line(&arr).ok_or_else(|| format!("line {}: invalid pose", n + 1))?;
        poses.push(pose);
    }
    Ok(poses)
}
