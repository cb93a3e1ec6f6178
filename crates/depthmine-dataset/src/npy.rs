//! NumPy `.npy` (format 1.0–3.0) for little-endian float32 arrays: the annotation format of
//! YouTube3D (one 5×N array per image).
//!
//! The reader trusts nothing in the header: every dimension, the element count and the byte
//! count are computed with checked arithmetic and must match the bytes actually present, so a
//! lying header is an error before anything is allocated.

use std::path::Path;

use crate::error::DatasetError;

const MAGIC: &[u8] = b"\x93NUMPY";
/// numpy itself allows at most 64 dimensions.
const MAX_DIMS: usize = 64;
/// A header longer than this is not one numpy writes.
const MAX_HEADER_BYTES: usize = 1 << 16;

/// A row-major float32 array.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// Dimensions, outermost first.
    pub shape: Vec<usize>,
    /// The elements in row-major (C) order.
    pub data: Vec<f32>,
}

impl NpyArray {
    /// N when this is a 5×N relative-depth annotation (rows y_A, x_A, y_B, x_B, r), the one
    /// shape every reader of the format accepts.
    pub fn annotation_pairs(&self) -> Option<usize> {
        match self.shape.as_slice() {
            [5, n] => Some(*n),
            _ => None,
        }
    }
}

/// The bytes of a `.npy` file holding `data` with `shape` (row-major).
pub fn write_npy_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_text}, }}");
    // Magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 4 * data.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    // Headers of ≤ 64 dimensions are far below 64 KiB, so version 1.0's u16 length suffices.
    let len = u16::try_from(header.len()).unwrap_or(u16::MAX);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Reads a little-endian float32 `.npy` file (C order, or Fortran order for 1-D and 2-D).
pub fn read_npy_f32(path: &Path) -> Result<NpyArray, DatasetError> {
    let bytes = std::fs::read(path).map_err(|e| DatasetError::io(path, e))?;
    parse_npy_f32(&bytes).map_err(|e| DatasetError::format(path, e.0))
}

/// Why bytes are not a float32 `.npy` array (the message says what is wrong).
pub type NpyError = crate::error::ParseError;

/// The header's text and where the data starts.
fn split_header(bytes: &[u8]) -> Result<(&str, usize), NpyError> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err("not a .npy file (bad magic)".into());
    }
    let (len, start): (usize, usize) = match bytes[6] {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(NpyError::from(format!("unsupported .npy version {v}"))),
    };
    if len > MAX_HEADER_BYTES {
        return Err(NpyError::from(format!(
            "header of {len} bytes (at most {MAX_HEADER_BYTES})"
        )));
    }
    let end = start.checked_add(len).ok_or("header length overflows")?;
    let header = bytes.get(start..end).ok_or_else(|| {
        format!(
            "truncated header ({len} bytes announced, {} present)",
            bytes.len() - start
        )
    })?;
    let header = std::str::from_utf8(header).map_err(|_| "header is not text".to_string())?;
    Ok((header, end))
}

/// The value text of `'key':` in a numpy header dict.
fn header_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let after = header.split_once(&format!("'{key}':"))?.1.trim_start();
    Some(after)
}

fn parse_shape(header: &str) -> Result<Vec<usize>, NpyError> {
    let value = header_value(header, "shape").ok_or("no shape in header")?;
    let inner = value
        .strip_prefix('(')
        .and_then(|v| v.split_once(')'))
        .map(|(inner, _)| inner)
        .ok_or("shape is not a tuple")?;
    let shape: Vec<usize> = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|e| format!("shape ({inner}): {s:?}: {e}")))
        .collect::<Result<_, _>>()?;
    if shape.len() > MAX_DIMS {
        return Err(NpyError::from(format!(
            "{} dimensions (at most {MAX_DIMS})",
            shape.len()
        )));
    }
    Ok(shape)
}

/// Parses the bytes of a `.npy` file; the error says what is wrong.
pub fn parse_npy_f32(bytes: &[u8]) -> Result<NpyArray, NpyError> {
    let (header, data_start) = split_header(bytes)?;
    let descr = header_value(header, "descr").ok_or("no descr in header")?;
    if !(descr.starts_with("'<f4'") || descr.starts_with("\"<f4\"")) {
        return Err(NpyError::from(format!("not little-endian float32: {}", header.trim())));
    }
    let fortran = match header_value(header, "fortran_order") {
        Some(v) if v.starts_with("True") => true,
        Some(v) if v.starts_with("False") => false,
        _ => return Err("no fortran_order in header".into()),
    };
    let shape = parse_shape(header)?;
    let count = shape
        .iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| format!("shape {shape:?} has more elements than memory can hold"))?;
    let body = &bytes[data_start..];
    let expected = count
        .checked_mul(4)
        .ok_or_else(|| format!("shape {shape:?} has more bytes than memory can hold"))?;
    if body.len() != expected {
        return Err(NpyError::from(format!(
            "{} data bytes for shape {shape:?} (expected {expected})",
            body.len()
        )));
    }
    let mut data: Vec<f32> = body
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if fortran && shape.len() == 2 {
        // Column-major (numpy saves a transposed array so): reorder to row-major.
        let (rows, cols) = (shape[0], shape[1]);
        data = (0..count).map(|k| data[(k % cols) * rows + k / cols]).collect();
    } else if fortran && shape.len() > 2 {
        return Err("Fortran order is supported for 1-D and 2-D arrays only".into());
    }
    Ok(NpyArray { shape, data })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_header(header: &str, body: &[u8]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&[1, 0]);
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(body);
        out
    }

    #[test]
    fn only_5_by_n_is_an_annotation() {
        let a = |shape: Vec<usize>| NpyArray {
            shape,
            data: Vec::new(),
        };
        assert_eq!(a(vec![5, 7]).annotation_pairs(), Some(7));
        assert_eq!(a(vec![5, 0]).annotation_pairs(), Some(0));
        for bad in [vec![5], vec![7, 5], vec![5, 2, 1], vec![]] {
            assert_eq!(a(bad).annotation_pairs(), None);
        }
    }

    #[test]
    fn round_trip_and_aligned_header() {
        let data: Vec<f32> = (0..15).map(|i| i as f32 * 0.5 - 1.0).collect();
        let bytes = write_npy_f32(&[5, 3], &data);
        let header_len = usize::from(u16::from_le_bytes([bytes[8], bytes[9]]));
        assert_eq!((10 + header_len) % 64, 0);
        assert_eq!(
            parse_npy_f32(&bytes),
            Ok(NpyArray {
                shape: vec![5, 3],
                data
            })
        );
        let empty = write_npy_f32(&[5, 0], &[]);
        assert_eq!(parse_npy_f32(&empty).map(|a| a.shape), Ok(vec![5, 0]));
    }

    #[test]
    fn reads_fortran_order() {
        // A 2×3 array [[1, 2, 3], [4, 5, 6]] stored column-major.
        let mut bytes = write_npy_f32(&[2, 3], &[1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);
        let len = usize::from(u16::from_le_bytes([bytes[8], bytes[9]]));
        let header = std::str::from_utf8(&bytes[10..10 + len])
            .expect("ascii header")
            .replace("'fortran_order': False", "'fortran_order': True ");
        bytes[10..10 + len].copy_from_slice(header.as_bytes());
        assert_eq!(
            parse_npy_f32(&bytes).map(|a| a.data),
            Ok(vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
        );
    }

    #[test]
    fn rejects_bad_files() {
        assert!(parse_npy_f32(b"hello").is_err());
        let mut bytes = write_npy_f32(&[5, 3], &[0.0; 15]);
        bytes.truncate(bytes.len() - 4);
        assert!(parse_npy_f32(&bytes).unwrap_err().0.contains("data bytes"));
    }

    /// Issue #12, finding 2: this header made `view` index out of bounds (the product of the
    /// shape wrapped in release builds).
    #[test]
    fn a_header_that_lies_about_its_size_is_an_error() {
        let lying = with_header(
            "{'descr': '<f4', 'fortran_order': False, 'shape': (5, 3689348814741910324), }\n",
            &[0u8; 16],
        );
        let e = parse_npy_f32(&lying).unwrap_err();
        assert!(e.0.contains("more") || e.0.contains("data bytes"), "{e}");
        let wraps = with_header(
            "{'descr': '<f4', 'fortran_order': False, 'shape': (4611686018427387904, 4), }\n",
            &[],
        );
        assert!(parse_npy_f32(&wraps).is_err());
        let big_header = {
            let mut b = MAGIC.to_vec();
            b.extend_from_slice(&[2, 0]);
            b.extend_from_slice(&u32::MAX.to_le_bytes());
            b
        };
        assert!(parse_npy_f32(&big_header).unwrap_err().0.contains("header"));
        let no_order = with_header("{'descr': '<f4', 'shape': (1,), }\n", &[0u8; 4]);
        assert!(parse_npy_f32(&no_order).is_err());
        let wrong_type = with_header("{'descr': '<f8', 'fortran_order': False, 'shape': (1,), }\n", &[0u8; 8]);
        assert!(parse_npy_f32(&wrong_type).unwrap_err().0.contains("float32"));
    }
}
