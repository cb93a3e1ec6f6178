//! Keypoint coordinates follow docs/architecture.md §3 ((0, 0) = centre of the top-left pixel):
//! a symmetric blob centred at a known sub-pixel position is found there.

use depthmine_features::{extract_features, Backend, GrayImage, SiftOptions};

fn blob_image(cx: f32, cy: f32) -> GrayImage {
    let (w, h) = (96u32, 96u32);
    let sigma = 4.0f32;
    let pixels = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let r2 = (x as f32 - cx).powi(2) + (y as f32 - cy).powi(2);
            0.1 + 0.8 * (-r2 / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    GrayImage {
        width: w,
        height: h,
        pixels,
    }
}

#[test]
fn a_blob_is_found_at_its_centre() {
    for backend in Backend::available() {
        for (cx, cy) in [(40.0f32, 30.0f32), (51.5, 47.25)] {
            let f = extract_features(&blob_image(cx, cy), &SiftOptions::default(), backend).expect("features");
            let nearest = f
                .keypoints
                .iter()
                .min_by(|a, b| ((a.x - cx).hypot(a.y - cy)).total_cmp(&(b.x - cx).hypot(b.y - cy)))
                .expect("a keypoint on the blob");
            let err = (nearest.x - cx).hypot(nearest.y - cy);
            eprintln!(
                "{}: blob at ({cx}, {cy}) found at ({:.3}, {:.3})",
                backend.name(),
                nearest.x,
                nearest.y
            );
            assert!(err < 0.1, "{}: {err} px off", backend.name());
        }
    }
}

#[test]
fn flat_and_tiny_images_are_handled() {
    for backend in Backend::available() {
        let flat = GrayImage {
            width: 64,
            height: 64,
            pixels: vec![0.5; 64 * 64],
        };
        assert!(extract_features(&flat, &SiftOptions::default(), backend)
            .expect("ok")
            .is_empty());
    }
    assert!(GrayImage::from_luma8(1, 1, &[0], "tiny").is_err());
}
