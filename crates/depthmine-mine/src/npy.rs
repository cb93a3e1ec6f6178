//! NumPy `.npy` (format 1.0) for little-endian float32 arrays: the annotation format of
//! YouTube3D (one 5×N array per image).

use std::path::Path;

use crate::error::MineError;

const MAGIC: &[u8] = b"\x93NUMPY";

/// A row-major float32 array.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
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
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Reads a little-endian float32 C-order `.npy` file.
pub fn read_npy_f32(path: &Path) -> Result<NpyArray, MineError> {
    let bytes = std::fs::read(path).map_err(|e| MineError::io(path, e))?;
    parse_npy_f32(&bytes).map_err(|message| MineError::Format {
        path: path.into(),
        message,
    })
}

fn parse_npy_f32(bytes: &[u8]) -> Result<NpyArray, String> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err("not a .npy file (bad magic)".into());
    }
    let (len, start) = match bytes[6] {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(format!("unsupported .npy version {v}")),
    };
    let header = bytes
        .get(start..start + len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or("truncated header")?;
    if !header.contains("'descr': '<f4'") {
        return Err(format!("not little-endian float32: {}", header.trim()));
    }
    let fortran = header.contains("'fortran_order': True");
    let shape_text = header
        .split("'shape':")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .ok_or("no shape in header")?;
    let shape: Vec<usize> = shape_text
        .trim()
        .trim_start_matches('(')
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|e| format!("shape {shape_text:?}: {e}")))
        .collect::<Result<_, _>>()?;
    let count: usize = shape.iter().product();
    let body = &bytes[start + len..];
    if body.len() != 4 * count {
        return Err(format!(
            "{} data bytes for shape {shape:?} (expected {})",
            body.len(),
            4 * count
        ));
    }
    let mut data: Vec<f32> = body
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if fortran && shape.len() == 2 {
        // Column-major (numpy saves a transposed array so): reorder to row-major.
        let (rows, cols) = (shape[0], shape[1]);
        data = (0..rows * cols).map(|k| data[(k % cols) * rows + k / cols]).collect();
    } else if fortran && shape.len() > 2 {
        return Err("Fortran order is supported for 1-D and 2-D arrays only".into());
    }
    Ok(NpyArray { shape, data })
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert!(parse_npy_f32(&bytes).unwrap_err().contains("data bytes"));
    }
}
