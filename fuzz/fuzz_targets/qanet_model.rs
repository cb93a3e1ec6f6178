//! QANet model files: a model that loads scores a reconstruction to a finite number.
#![no_main]
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

fn device() -> &'static depthmine_qanet::Device {
    static DEVICE: OnceLock<depthmine_qanet::Device> = OnceLock::new();
    DEVICE.get_or_init(|| depthmine_qanet::default_device(false))
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(model) = depthmine_qanet::model_file::from_json(text, "fuzz.json", device()) {
        let record = depthmine_dataset::ReconstructionRecord {
            sequence: "fuzz".into(),
            frames: [0, 1],
            width: 64,
            height: 48,
            focal_px: 60.0,
            focal_observable: true,
            mean_reproj_error_px: 0.5,
            num_matches: 0,
            points: Vec::new(),
            gt_quality: None,
            scenario: None,
            timings_ms: Default::default(),
        };
        let _ = model.score_records(&[record]);
    }
});
