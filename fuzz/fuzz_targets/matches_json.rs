//! The matches file of `two-view`: a parsed file is one the engine accepts without panicking.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(file) = depthmine_geometry::MatchesFile::parse(text) {
        assert!(file.count_in_margin() <= file.matches.len());
        let matches = file.to_matches();
        // Bounded work: the engine on at most 64 matches with few RANSAC trials.
        let mut options = depthmine_geometry::TwoViewOptions::default();
        options.fundamental.ransac.max_trials = 50;
        options.fundamental.ransac.min_trials = 16;
        let _ = depthmine_geometry::reconstruct_two_view(&matches[..matches.len().min(64)], file.size(), &options);
    }
});
