//! Per-video manifests from other jobs' shard folders: a manifest that parses has only safe paths.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = depthmine_dataset::manifest::parse_manifest(data) {
        for r in &m.images {
            for p in [&r.image_path, &r.annotation_path] {
                assert!(!p.starts_with('/') && !p.split(['/', '\\']).any(|c| c == ".."), "{p}");
            }
        }
        assert!(depthmine_dataset::check_file_name(&m.video_id).is_ok());
    }
});
