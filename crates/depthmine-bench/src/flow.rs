//! The miner's pre-screen measurement (sparse flow between two frames) on image files, so
//! `bench/mine/prescreen.py` can set it beside OpenCV's tracker on the same frames: one JSON
//! line per pair.

use std::time::Instant;

use anyhow::{bail, Context, Result};
use depthmine_features::{length_quantile, sparse_flow, track_lengths, FlowFrame, FlowOptions};

/// Median time over `reps` of preparing each frame and of tracking the pair, ms.
/// `overrides`: `width=…`, `corners=…`, `radius=…`, `levels=…`, `iterations=…`, `distance=…` (the defaults
/// otherwise), then the images.
pub fn run(reps: usize, args: &[String]) -> Result<()> {
    let mut options = FlowOptions::default();
    let mut images = Vec::new();
    for a in args {
        let Some((key, value)) = a.split_once('=') else {
            images.push(a.clone());
            continue;
        };
        let n: usize = value.parse().with_context(|| a.clone())?;
        match key {
            "width" => options.width_px = n as u32,
            "corners" => options.max_corners = n,
            "radius" => options.window_radius_px = n,
            "levels" => options.pyramid_levels = n,
            "iterations" => options.max_iterations = n,
            "distance" => options.min_distance_px = n as f32,
            _ => bail!("unknown flow option {key}"),
        }
    }
    if images.is_empty() || images.len() % 2 != 0 || reps == 0 {
        bail!("flow needs REPS ≥ 1 and pairs of images");
    }
    let read =
        |path: &str| -> Result<image::RgbImage> { Ok(image::open(path).with_context(|| path.to_string())?.to_rgb8()) };
    let prepare = |rgb: &image::RgbImage| -> Result<FlowFrame> {
        let (w, h) = rgb.dimensions();
        Ok(FlowFrame::from_rgb8(w, h, rgb.as_raw(), 3 * w as usize, &options)?)
    };
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for pair in images.chunks_exact(2) {
        let (mut prepare_ms, mut track_ms) = (Vec::new(), Vec::new());
        let mut last = None;
        let (ra, rb) = (read(&pair[0])?, read(&pair[1])?);
        for _ in 0..reps {
            let t = Instant::now();
            let (a, b) = (prepare(&ra)?, prepare(&rb)?);
            prepare_ms.push(t.elapsed().as_secs_f64() * 1e3 / 2.0);
            let t = Instant::now();
            let flow = sparse_flow(&a, &b, &options);
            track_ms.push(t.elapsed().as_secs_f64() * 1e3);
            last = Some((a, b, flow));
        }
        let (a, b, flow) = last.expect("reps ≥ 1");
        // Percentiles of the checked tracks (the screen's statistic is chosen on them).
        let lengths = track_lengths(&a, &b, &options);
        let pct = |q: f32| length_quantile(&lengths, q);
        let line = serde_json::json!({
            "a": pair[0], "b": pair[1], "median_px": flow.median_px, "tracked": flow.tracked,
            "corners": flow.corners, "p80_px": pct(0.8), "p90_px": pct(0.9), "prepare_ms": median(prepare_ms), "track_ms": median(track_ms),
        });
        println!("{line}");
    }
    Ok(())
}
