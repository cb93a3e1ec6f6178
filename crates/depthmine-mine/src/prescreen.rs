//! The pre-screen before SIFT: a planned pair whose two frames barely moved against each other
//! (80 % of the corners tracked between them moved less than `PrescreenOptions::min_flow_px`
//! at 320 columns) is dropped before either frame is SIFT'd. τ rejects such pairs anyway (on
//! the benchmark clips no pair it kept is below 4.2 px), and on real footage a static camera
//! is common: tripod shots, talking heads. A pair the tracker cannot measure (no texture,
//! fewer than `PrescreenOptions::min_tracks` tracks survive) is kept.

use std::collections::BTreeSet;
use std::time::Instant;

use depthmine_dataset::manifest::ScreenedPair;
use depthmine_features::{flow_below, FlowFrame};
use rayon::prelude::*;

use crate::frame_window::FrameWindow;
use crate::options::PrescreenOptions;
use crate::plan::FramePair;

/// The pairs a screen let through, and those it dropped with their flows.
pub struct Screened {
    /// The pairs to reconstruct, in their planned order.
    pub kept: Vec<FramePair>,
    /// The dropped pairs, each with its flow (the quantile, pixels at 320 columns) and tracks.
    pub dropped: Vec<ScreenedPair>,
    /// CPU time of the screen, ms (summed over the parallel work).
    pub cpu_ms: f64,
}

/// Screens `pairs` on the previews of their frames in `window` (the frames themselves where a
/// source gave no preview).
pub fn screen_pairs(pairs: &[FramePair], window: &FrameWindow, options: &PrescreenOptions) -> Screened {
    let indices: BTreeSet<usize> = pairs.iter().flat_map(|p| [p.first, p.second]).collect();
    let prepared: Vec<(usize, Option<FlowFrame>, f64)> = indices
        .into_par_iter()
        .map(|i| {
            let t = Instant::now();
            let flow_frame = window.get(i).and_then(|held| {
                let f = held.preview.as_ref().unwrap_or(&held.frame);
                let (w, h) = (f.size.width, f.size.height);
                FlowFrame::from_rgb8(w, h, &f.rgb, 3 * w as usize, &options.flow).ok()
            });
            (i, flow_frame, t.elapsed().as_secs_f64() * 1e3)
        })
        .collect();
    let mut cpu_ms: f64 = prepared.iter().map(|p| p.2).sum();
    let frame = |i: usize| {
        prepared
            .binary_search_by_key(&i, |p| p.0)
            .ok()
            .and_then(|k| prepared[k].1.as_ref())
    };
    // Each pair's flow and tracks when it is below the threshold on enough tracks.
    let flows: Vec<(Option<(f32, usize)>, f64)> = pairs
        .par_iter()
        .map(|p| {
            let t = Instant::now();
            let below = match (frame(p.first), frame(p.second)) {
                (Some(a), Some(b)) => flow_below(a, b, options.quantile, options.min_flow_px, &options.flow)
                    .filter(|f| f.tracked >= options.min_tracks)
                    .map(|f| (f.flow_px, f.tracked)),
                _ => None,
            };
            (below, t.elapsed().as_secs_f64() * 1e3)
        })
        .collect();
    let (mut kept, mut dropped) = (Vec::new(), Vec::new());
    for (&pair, (below, ms)) in pairs.iter().zip(flows) {
        cpu_ms += ms;
        match below {
            Some((flow_px, tracks)) => dropped.push(ScreenedPair {
                first: pair.first,
                second: pair.second,
                flow_px,
                tracks,
            }),
            None => kept.push(pair),
        }
    }
    Screened { kept, dropped, cpu_ms }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame_window::HeldFrame;
    use depthmine_video::{Frame, FrameSize};

    /// A textured 320×180 frame shifted `dx` pixels to the right.
    fn frame(index: usize, dx: f32) -> HeldFrame {
        let (w, h) = (320usize, 180usize);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (x as f32 - dx, y as f32);
                let g = 128.0
                    + 40.0 * (0.11 * u + 0.05 * v).sin()
                    + 30.0 * (0.07 * u - 0.13 * v + 1.0).sin()
                    + 20.0 * (0.23 * u + 0.17 * v + 2.0).sin();
                let g = g.clamp(0.0, 255.0) as u8;
                rgb.extend([g, g, g]);
            }
        }
        HeldFrame::new(Frame {
            index,
            size: FrameSize {
                width: w as u32,
                height: h as u32,
            },
            rgb,
            time_s: None,
        })
    }

    #[test]
    fn pairs_that_barely_moved_are_dropped_and_the_rest_kept_in_order() {
        let mut window = FrameWindow::new();
        // Frame k is shifted by its own amount: 0→4 moves 1 px, 0→8 moves 6 px, 4→8 5 px.
        for (k, dx) in [(0, 0.0), (4, 1.0), (8, 6.0), (12, 6.5)] {
            window.insert(frame(k, dx));
        }
        let pair = |first, second| FramePair { first, second };
        let pairs = vec![pair(0, 4), pair(0, 8), pair(4, 8), pair(8, 12), pair(12, 16)];
        let options = PrescreenOptions::default();
        let screened = screen_pairs(&pairs, &window, &options);
        let dropped: Vec<FramePair> = screened.dropped.iter().map(|d| pair(d.first, d.second)).collect();
        assert_eq!(dropped, vec![pair(0, 4), pair(8, 12)]);
        for d in &screened.dropped {
            assert!(
                d.flow_px < options.min_flow_px && d.tracks >= options.min_tracks,
                "{d:?}"
            );
        }
        // Frame 16 was never decoded: unmeasurable, so kept for the later stages to report.
        assert_eq!(screened.kept, vec![pair(0, 8), pair(4, 8), pair(12, 16)]);
    }
}
