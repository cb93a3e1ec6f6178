//! glibc malloc tuning for the binary: big buffers (frames, OpenCV's SIFT pyramids) reuse the
//! heap instead of being mapped and unmapped per use.
//!
//! By default glibc serves allocations above a dynamic threshold (128 KiB at start) with
//! `mmap` and gives the memory back on `free`, and trims the heap's top when it holds more than
//! twice that free. Mining allocates and frees a frame's SIFT scale space for every frame
//! (~13 MiB at 640×360 by our count: 6 Gaussian and 5 difference levels of floats per octave),
//! so every frame paid fresh, zeroed pages: 68 500 page faults for mining bikes.mp4, 12 100
//! with the fixed thresholds below, and 6–10 % less CPU time
//! (docs/benchmarks.md). Peak memory is the live data plus at most the trim threshold per
//! arena (mining a 10-minute 720p clip: 130 MiB instead of 119).

/// Allocations above this are mapped on their own (glibc's largest allowed: 32 MiB).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MMAP_THRESHOLD_BYTES: libc::c_int = 32 << 20;
/// Free memory at the heap's top above this is given back to the system.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const TRIM_THRESHOLD_BYTES: libc::c_int = 128 << 20;

/// Fixes glibc's mmap and trim thresholds, unless the user tuned malloc through the
/// environment (`MALLOC_*` variables or `GLIBC_TUNABLES` with malloc settings), which wins.
/// Elsewhere (musl, macOS) it does nothing.
#[allow(unsafe_code)]
pub fn tune() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        let user_tuned = std::env::vars_os().any(|(k, v)| {
            let k = k.to_string_lossy();
            k.starts_with("MALLOC_") || (k == "GLIBC_TUNABLES" && v.to_string_lossy().contains("malloc"))
        });
        if !user_tuned {
            // SAFETY: mallopt only sets allocator parameters; called before any thread exists.
            unsafe {
                libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES);
                libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES);
            }
        }
    }
}
