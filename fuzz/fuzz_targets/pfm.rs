//! PFM ground-truth disparity: any bytes give an image of width × height × channels floats, or an error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(img) = depthmine_groundtruth::parse_pfm(data) {
        assert_eq!(img.data.len(), img.width * img.height * img.channels);
        let _ = img.get(img.width - 1, img.height - 1, img.channels - 1);
    }
});
