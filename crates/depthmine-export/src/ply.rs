//! Coloured points as a binary little-endian PLY (what MeshLab, CloudCompare and Open3D read).

/// The PLY file of `points` (position in any frame, 8-bit RGB): `float` x, y, z and `uchar`
/// red, green, blue per vertex. Positions are stored as 32-bit floats, as viewers expect.
pub fn ply_bytes(points: &[([f64; 3], [u8; 3])]) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment written by depthmine {}\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
        env!("CARGO_PKG_VERSION"),
        points.len()
    );
    let mut out = header.into_bytes();
    out.reserve(points.len() * 15);
    for (xyz, rgb) in points {
        for v in xyz {
            out.extend_from_slice(&(*v as f32).to_le_bytes());
        }
        out.extend_from_slice(rgb);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_holds_fifteen_bytes_per_vertex_after_the_header() {
        let pts = [([1.0, -2.0, 3.5], [1, 2, 3]), ([0.0, 0.0, 1.0], [255, 0, 7])];
        let b = ply_bytes(&pts);
        let end = b"end_header\n";
        let at = b.windows(end.len()).position(|w| w == end).expect("header") + end.len();
        assert!(std::str::from_utf8(&b[..at])
            .expect("ascii")
            .contains("element vertex 2\n"));
        assert_eq!(b.len() - at, 30);
        assert_eq!(f32::from_le_bytes(b[at + 4..at + 8].try_into().expect("4")), -2.0);
        assert_eq!(&b[at + 27..at + 30], &[255, 0, 7]);
    }
}
