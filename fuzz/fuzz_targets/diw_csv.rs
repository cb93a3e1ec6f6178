//! The DIW annotation CSV: any text gives samples with in-range pairs, or an error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(samples) = depthmine_depth::parse_diw_csv(text, std::path::Path::new("fuzz/DIW.csv")) {
        for s in &samples {
            for p in &s.pairs {
                for c in [p.y_a, p.x_a, p.y_b, p.x_b] {
                    assert!((0.0..=1.0).contains(&c), "{c}");
                }
            }
        }
    }
});
