//! The tracker on textures moved by known amounts, flat frames and noise.

use super::*;

/// A smooth random texture (sums of sinusoids), sampled at `shift` (pixels of the full
/// image), as interleaved RGB.
fn texture(width: usize, height: usize, shift: [f32; 2]) -> Vec<u8> {
    let waves: Vec<[f32; 4]> = (0..24)
        .map(|k| {
            let k = k as f32;
            let angle = k * 2.399;
            let freq = 0.02 + 0.013 * (k % 7.0);
            [freq * angle.cos(), freq * angle.sin(), k * 1.7, 9.0 / (1.0 + 0.2 * k)]
        })
        .collect();
    let mut rgb = Vec::with_capacity(width * height * 3);
    for y in 0..height {
        for x in 0..width {
            let (px, py) = (x as f32 - shift[0], y as f32 - shift[1]);
            let v: f32 = waves.iter().map(|w| w[3] * (w[0] * px + w[1] * py + w[2]).sin()).sum();
            let g = (128.0 + v * 3.0).clamp(0.0, 255.0) as u8;
            rgb.extend([g, g, g]);
        }
    }
    rgb
}

fn frame(rgb: &[u8], width: usize, height: usize) -> FlowFrame {
    FlowFrame::from_rgb8(width as u32, height as u32, rgb, 3 * width, &FlowOptions::default()).expect("frame")
}

#[test]
fn a_known_shift_is_measured_at_the_reference_width() {
    let (w, h) = (640, 272);
    let a = texture(w, h, [0.0, 0.0]);
    let fa = frame(&a, w, h);
    assert_eq!(fa.size(), (320, 136));
    assert_eq!(fa.corners().len(), FlowOptions::default().max_corners);
    // 0, a few pixels (the pre-screen's threshold), and a large move the pyramid must find.
    for shift in [[0.0, 0.0], [3.0, 2.0], [-5.0, 1.5], [30.0, -12.0]] {
        let fb = frame(&texture(w, h, shift), w, h);
        let flow = sparse_flow(&fa, &fb, &FlowOptions::default());
        // At 320 columns a shift of the 640-column frame is halved.
        let expected = 0.5 * (shift[0] * shift[0] + shift[1] * shift[1]).sqrt();
        let median = flow.median_px.expect("tracked");
        assert!(
            (median - expected).abs() < 0.15,
            "shift {shift:?}: {median} vs {expected}"
        );
        assert!(flow.tracked * 2 > flow.corners, "{flow:?}");
        let lengths = track_lengths(&fa, &fb, &FlowOptions::default());
        for quantile in [0.5, 0.8, 0.9] {
            for threshold in [1.0, 2.0, 3.0, 20.0] {
                let below = flow_below(&fa, &fb, quantile, threshold, &FlowOptions::default());
                let expected = length_quantile(&lengths, quantile)
                    .filter(|&v| v < threshold)
                    .map(|flow_px| FlowBelow {
                        flow_px,
                        tracked: lengths.len(),
                    });
                assert_eq!(below, expected, "{shift:?}: quantile {quantile} below {threshold}");
            }
        }
    }
}

#[test]
fn unrelated_or_flat_frames_track_little() {
    let (w, h) = (320, 180);
    let flat = vec![90u8; w * h * 3];
    let f = frame(&flat, w, h);
    assert!(f.corners().is_empty());
    let flow = sparse_flow(&f, &f, &FlowOptions::default());
    assert_eq!((flow.tracked, flow.median_px), (0, None));
    // Noise against other noise: the round trip rejects most tracks.
    let noise = |seed: u64| -> Vec<u8> {
        let mut s = seed;
        (0..w * h)
            .flat_map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let g = (s >> 56) as u8;
                [g, g, g]
            })
            .collect()
    };
    let (a, b) = (frame(&noise(1), w, h), frame(&noise(2), w, h));
    let flow = sparse_flow(&a, &b, &FlowOptions::default());
    assert!(flow.tracked * 4 < flow.corners, "{flow:?}");
}

#[test]
fn bad_sizes_and_options_are_errors() {
    assert!(matches!(
        FlowFrame::from_rgb8(12, 12, &[0; 432], 36, &FlowOptions::default()),
        Err(FeatureError::TooSmall { .. })
    ));
    assert!(matches!(
        FlowFrame::from_rgb8(64, 64, &[0; 100], 192, &FlowOptions::default()),
        Err(FeatureError::BufferSize { .. })
    ));
    let bad = FlowOptions {
        quality_level: 0.0,
        ..FlowOptions::default()
    };
    assert!(bad.validate().is_err());
}

/// The derivatives are Scharr's at every inner pixel, as written out per index, to the bit,
/// and 0 on the border; on sizes down to 3×3 and a level too small to have an inside.
#[test]
fn scharr_derivatives_match_the_formula_to_the_bit() {
    for (w, h) in [(37usize, 11usize), (3, 3), (2, 5)] {
        let pixels: Vec<f32> = (0..w * h).map(|i| ((i * 7919) % 251) as f32 * 0.37).collect();
        let level = Level::new(w, h, pixels.clone());
        let p = |x: usize, y: usize| pixels[y * w + x];
        for y in 0..h {
            for x in 0..w {
                let (dx, dy) = if x == 0 || y == 0 || x + 1 >= w || y + 1 >= h {
                    (0.0, 0.0)
                } else {
                    (
                        (3.0 * (p(x + 1, y - 1) - p(x - 1, y - 1) + p(x + 1, y + 1) - p(x - 1, y + 1))
                            + 10.0 * (p(x + 1, y) - p(x - 1, y)))
                            / 32.0,
                        (3.0 * (p(x - 1, y + 1) - p(x - 1, y - 1) + p(x + 1, y + 1) - p(x + 1, y - 1))
                            + 10.0 * (p(x, y + 1) - p(x, y - 1)))
                            / 32.0,
                    )
                };
                let i = y * w + x;
                assert_eq!(
                    (level.dx[i].to_bits(), level.dy[i].to_bits()),
                    (f32::to_bits(dx), f32::to_bits(dy)),
                    "{w}×{h} at ({x}, {y})"
                );
            }
        }
    }
}
