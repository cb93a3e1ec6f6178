//! Portable Float Map (PFM) reader and writer: `Pf` (1 channel) or `PF`
//! (3 channels), a scale whose sign gives the byte order, rows stored
//! bottom to top. Returned images are top to bottom.

use std::path::Path;

use crate::error::GroundTruthError;

/// A float image, row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct PfmImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// 1 (greyscale) or 3 (colour).
    pub channels: usize,
    /// Row-major values, top row first.
    pub data: Vec<f32>,
}

impl PfmImage {
    /// Channel `c` of pixel (x, y).
    pub fn get(&self, x: usize, y: usize, c: usize) -> f32 {
        self.data[(y * self.width + x) * self.channels + c]
    }
}

/// Largest side accepted, to refuse absurd headers before allocating.
const MAX_SIDE: usize = 1 << 16;

/// Reads a PFM file.
pub fn read_pfm(path: &Path) -> Result<PfmImage, GroundTruthError> {
    let bytes = std::fs::read(path).map_err(|e| GroundTruthError::io(path, e))?;
    parse_pfm(&bytes).map_err(|e| GroundTruthError::format(path, e.0))
}

/// Why bytes are not a PFM image (the message says what is wrong).
pub type PfmError = depthmine_dataset::ParseError;

/// Parses the bytes of a PFM file.
pub fn parse_pfm(bytes: &[u8]) -> Result<PfmImage, PfmError> {
    // Three whitespace-separated header tokens (type, "w h", scale), then one whitespace byte.
    let mut pos = 0;
    let mut tokens = Vec::with_capacity(4);
    while tokens.len() < 4 {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos || pos - start > 32 {
            return Err("truncated or malformed PFM header".into());
        }
        tokens.push(String::from_utf8_lossy(&bytes[start..pos]).into_owned());
    }
    // One whitespace byte ends the header; "\r\n" counts as one (files written on Windows).
    if bytes.get(pos..pos + 2) == Some(b"\r\n") {
        pos += 2;
    } else {
        pos += 1;
    }
    let channels = match tokens[0].as_str() {
        "Pf" => 1,
        "PF" => 3,
        other => return Err(PfmError::from(format!("not a PFM file (magic {other:?})"))),
    };
    let width: usize = tokens[1].parse().map_err(|_| format!("bad width {:?}", tokens[1]))?;
    let height: usize = tokens[2].parse().map_err(|_| format!("bad height {:?}", tokens[2]))?;
    let scale: f32 = tokens[3].parse().map_err(|_| format!("bad scale {:?}", tokens[3]))?;
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(PfmError::from(format!("absurd size {width}×{height}")));
    }
    if scale == 0.0 || !scale.is_finite() {
        return Err(PfmError::from(format!("bad scale {scale}")));
    }
    let little_endian = scale < 0.0;
    // Sides ≤ 2^16 and ≤ 3 channels: the count fits in usize on 64-bit targets; checked anyway.
    let count = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(channels))
        .ok_or("size overflows")?;
    let expected = count.checked_mul(4).ok_or("size overflows")?;
    let body = bytes.get(pos..).unwrap_or(&[]);
    if body.len() < expected {
        return Err(PfmError::from(format!(
            "truncated: {} data bytes, {expected} expected",
            body.len()
        )));
    }
    if body.len() > expected {
        return Err(PfmError::from(format!(
            "{} bytes after the {expected} data bytes of a {width}×{height} image (a header misread?)",
            body.len() - expected
        )));
    }
    let mut data = vec![0f32; count];
    let row_len = width * channels;
    for (file_row, chunk) in body[..count * 4].chunks_exact(row_len * 4).enumerate() {
        let y = height - 1 - file_row;
        for (k, b) in chunk.chunks_exact(4).enumerate() {
            let raw = [b[0], b[1], b[2], b[3]];
            data[y * row_len + k] = if little_endian {
                f32::from_le_bytes(raw)
            } else {
                f32::from_be_bytes(raw)
            };
        }
    }
    Ok(PfmImage {
        width,
        height,
        channels,
        data,
    })
}

/// Writes a PFM file (little-endian), atomically (`depthmine_dataset::write_atomically`).
pub fn write_pfm(path: &Path, image: &PfmImage) -> Result<(), GroundTruthError> {
    if image.data.len() != image.width * image.height * image.channels || !(image.channels == 1 || image.channels == 3)
    {
        return Err(GroundTruthError::format(path, "image buffer does not match its size"));
    }
    let mut out = Vec::with_capacity(image.data.len() * 4 + 32);
    let magic = if image.channels == 1 { "Pf" } else { "PF" };
    out.extend_from_slice(format!("{magic}\n{} {}\n-1.0\n", image.width, image.height).as_bytes());
    let row_len = image.width * image.channels;
    for y in (0..image.height).rev() {
        for v in &image.data[y * row_len..(y + 1) * row_len] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    depthmine_dataset::write_atomically(path, &out).map_err(|e| match e {
        depthmine_dataset::DatasetError::Io { path, source } => GroundTruthError::io(path, source),
        other => GroundTruthError::format(path, other.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_values_and_row_order() {
        let dir = std::env::temp_dir().join(format!("depthmine-pfm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("tmp dir");
        let path = dir.join("a.pfm");
        let image = PfmImage {
            width: 3,
            height: 2,
            channels: 1,
            data: vec![1.0, 2.0, 3.0, 4.0, f32::INFINITY, -6.5],
        };
        write_pfm(&path, &image).expect("write");
        let back = read_pfm(&path).expect("read");
        assert_eq!(back, image);
        assert_eq!(back.get(0, 1, 0), 4.0);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn truncated_and_malformed_files_are_errors() {
        assert!(parse_pfm(b"Pf\n2 2\n-1.0\n\0\0\0\0")
            .expect_err("must fail")
            .0
            .contains("truncated"));
        assert!(parse_pfm(b"P5\n2 2\n255\n")
            .expect_err("must fail")
            .0
            .contains("not a PFM"));
        assert!(parse_pfm(b"Pf\n0 2\n-1.0\n")
            .expect_err("must fail")
            .0
            .contains("absurd"));
        assert!(parse_pfm(b"Pf").is_err());
        assert!(parse_pfm(b"").is_err());
    }

    /// Issue #12, finding 8: a "\r\n" after the scale shifted every float by a byte, and
    /// trailing bytes were accepted.
    #[test]
    fn crlf_headers_read_right_and_trailing_bytes_are_errors() {
        let mut body = Vec::new();
        for v in [1.5f32, -2.0, 3.25, 4.0] {
            body.extend_from_slice(&v.to_le_bytes());
        }
        let crlf = [b"Pf\r\n2 2\r\n-1.0\r\n".as_slice(), &body].concat();
        let img = parse_pfm(&crlf).expect("CRLF header");
        // Rows are stored bottom to top.
        assert_eq!(img.data, vec![3.25, 4.0, 1.5, -2.0]);
        let trailing = [b"Pf\n2 2\n-1.0\n".as_slice(), &body, b"xx"].concat();
        assert!(parse_pfm(&trailing).expect_err("trailing").0.contains("bytes after"));
    }
}
