//! A NumPy float32 array pickled with protocol 2, as the YouTube3D release stores annotations.
//!
//! The opcodes are the ones Python 3's `pickle.dumps(array, protocol=2)` writes with NumPy 1.x
//! (byte for byte, memo entries included): `numpy.core.multiarray._reconstruct`, a dtype
//! `'f4'` state, and the raw data as `_codecs.encode(<latin-1 text>, 'latin1')`. That last
//! form is what lets Python 2.7 and 3 both read it with a plain `pickle.load` (a Python 2
//! `str` would need `encoding='latin1'` in Python 3); NumPy 2 still resolves `numpy.core`.

/// The pickle (protocol 2) of a C-order little-endian float32 array of `shape` holding `data`.
pub fn numpy_pickle_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    let mut w = PickleWriter::default();
    w.raw(b"\x80\x02");
    w.global("numpy.core.multiarray", "_reconstruct");
    w.global("numpy", "ndarray");
    w.int(0);
    w.op(b'\x85'); // TUPLE1
    w.memoize();
    let encode = w.global("_codecs", "encode");
    w.unicode(b"b");
    let latin1 = w.unicode(b"latin1");
    w.op(b'\x86'); // TUPLE2
    w.memoize();
    w.op(b'R'); // REDUCE
    w.memoize();
    w.op(b'\x87'); // TUPLE3
    w.memoize();
    w.op(b'R');
    w.memoize();
    // The state: (version 1, shape, dtype, is_fortran False, data).
    w.op(b'(');
    w.int(1);
    // Python writes tuples of up to three items with TUPLE1-3, longer ones after a MARK.
    if shape.len() > 3 {
        w.op(b'(');
    }
    for &n in shape {
        w.int(n as i64);
    }
    w.op(match shape.len() {
        0 => b')',
        1 => b'\x85',
        2 => b'\x86',
        3 => b'\x87',
        _ => b't',
    });
    w.memoize();
    w.global("numpy", "dtype");
    w.unicode(b"f4");
    w.op(b'\x89'); // NEWFALSE
    w.op(b'\x88'); // NEWTRUE
    w.op(b'\x87');
    w.memoize();
    w.op(b'R');
    w.memoize();
    w.op(b'(');
    w.int(3);
    w.unicode(b"<");
    w.raw(b"NNN");
    w.raw(b"J\xff\xff\xff\xffJ\xff\xff\xff\xff");
    w.int(0);
    w.op(b't');
    w.memoize();
    w.op(b'b'); // BUILD (dtype state)
    w.op(b'\x89');
    w.get(encode);
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    w.unicode(&latin1_as_utf8(&bytes));
    w.get(latin1);
    w.op(b'\x86');
    w.memoize();
    w.op(b'R');
    w.memoize();
    w.op(b't');
    w.memoize();
    w.op(b'b');
    w.op(b'.');
    w.out
}

/// Each byte as the code point of the same value (what `bytes.decode('latin1')` gives), as UTF-8.
fn latin1_as_utf8(bytes: &[u8]) -> Vec<u8> {
    bytes.iter().map(|&b| b as char).collect::<String>().into_bytes()
}

#[derive(Default)]
struct PickleWriter {
    out: Vec<u8>,
    memo: u32,
}

impl PickleWriter {
    fn raw(&mut self, b: &[u8]) {
        self.out.extend_from_slice(b);
    }

    fn op(&mut self, b: u8) {
        self.out.push(b);
    }

    /// BINPUT / LONG_BINPUT the top of the stack; returns its memo index.
    fn memoize(&mut self) -> u32 {
        let k = self.memo;
        if k < 256 {
            self.out.extend_from_slice(&[b'q', k as u8]);
        } else {
            self.out.push(b'r');
            self.out.extend_from_slice(&k.to_le_bytes());
        }
        self.memo += 1;
        k
    }

    fn get(&mut self, k: u32) {
        if k < 256 {
            self.out.extend_from_slice(&[b'h', k as u8]);
        } else {
            self.out.push(b'j');
            self.out.extend_from_slice(&k.to_le_bytes());
        }
    }

    fn global(&mut self, module: &str, name: &str) -> u32 {
        self.out.push(b'c');
        self.raw(module.as_bytes());
        self.out.push(b'\n');
        self.raw(name.as_bytes());
        self.out.push(b'\n');
        self.memoize()
    }

    fn int(&mut self, v: i64) {
        if (0..256).contains(&v) {
            self.out.extend_from_slice(&[b'K', v as u8]);
        } else if (0..65536).contains(&v) {
            self.out.push(b'M');
            self.out.extend_from_slice(&(v as u16).to_le_bytes());
        } else if let Ok(v32) = i32::try_from(v) {
            self.out.push(b'J');
            self.out.extend_from_slice(&v32.to_le_bytes());
        } else {
            // LONG1: little-endian two's complement.
            let b = v.to_le_bytes();
            self.out.extend_from_slice(&[b'\x8a', 8]);
            self.out.extend_from_slice(&b);
        }
    }

    fn unicode(&mut self, utf8: &[u8]) -> u32 {
        self.out.push(b'X');
        self.out.extend_from_slice(&(utf8.len() as u32).to_le_bytes());
        self.raw(utf8);
        self.memoize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `pickle.dumps(np.arange(10, dtype='<f4').reshape(5, 2), protocol=2)` under Python 3.11
    /// and NumPy 1.24, copied from `repr()`.
    const NUMPY_1_24: &[u8] = b"\x80\x02cnumpy.core.multiarray\n_reconstruct\nq\x00cnumpy\nndarray\nq\x01K\x00\x85q\x02c_codecs\nencode\nq\x03X\x01\x00\x00\x00bq\x04X\x06\x00\x00\x00latin1q\x05\x86q\x06Rq\x07\x87q\x08Rq\t(K\x01K\x05K\x02\x86q\ncnumpy\ndtype\nq\x0bX\x02\x00\x00\x00f4q\x0c\x89\x88\x87q\rRq\x0e(K\x03X\x01\x00\x00\x00<q\x0fNNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tq\x10b\x89h\x03X-\x00\x00\x00\x00\x00\x00\x00\x00\x00\xc2\x80?\x00\x00\x00@\x00\x00@@\x00\x00\xc2\x80@\x00\x00\xc2\xa0@\x00\x00\xc3\x80@\x00\x00\xc3\xa0@\x00\x00\x00A\x00\x00\x10Aq\x11h\x05\x86q\x12Rq\x13tq\x14b.";

    #[test]
    fn same_bytes_as_python_and_numpy() {
        let data: Vec<f32> = (0..10).map(|v| v as f32).collect();
        assert_eq!(numpy_pickle_f32(&[5, 2], &data), NUMPY_1_24);
    }

    #[test]
    fn bytes_above_127_become_two_byte_utf8() {
        assert_eq!(latin1_as_utf8(&[0x41, 0xc0, 0x00]), vec![0x41, 0xc3, 0x80, 0x00]);
    }
}
