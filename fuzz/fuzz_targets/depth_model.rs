//! Depth model files: a header that lies about sizes is an error, never a panic or a huge allocation.
#![no_main]
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

fn device() -> &'static depthmine_qanet::Device {
    static DEVICE: OnceLock<depthmine_qanet::Device> = OnceLock::new();
    DEVICE.get_or_init(|| depthmine_depth::cpu_device(false))
}

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = depthmine_depth::model_from_bytes(data, std::path::Path::new("fuzz.dmd"), device()) {
        assert!(m.size.height > 0 && m.size.width > 0 && m.size.height <= 4096 && m.size.width <= 4096);
    }
});
