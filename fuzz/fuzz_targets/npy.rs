//! `.npy` annotations: any bytes give an array whose shape matches its data, or an error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(a) = depthmine_dataset::parse_npy_f32(data) {
        let count: usize = a.shape.iter().product();
        assert_eq!(count, a.data.len());
        // What a reader of a 5×N annotation does next.
        if a.shape.len() == 2 && a.shape[0] == 5 {
            let n = a.shape[1];
            let _ = a.data[4 * n..].iter().sum::<f32>();
        }
    }
});
