//! Drawing an image's relative-depth pairs as in the paper's Fig. 4: the closer point of each
//! pair red, the farther blue, joined by a thin white line.

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_circle_mut, draw_line_segment_mut};

use depthmine_dataset::NpyArray;

/// An annotation that is not a 5×N array.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("annotation shape {shape:?} {why}")]
pub struct BadAnnotation {
    /// The array's shape.
    pub shape: Vec<usize>,
    /// What is wrong with it.
    pub why: String,
}

/// `image` with at most `max_pairs` pairs of a 5×N annotation (y_A, x_A, y_B, x_B, r; [0, 1]
/// coordinates) drawn on it. Errors when the array is not 5×N.
pub fn draw_pairs(image: &RgbImage, annotation: &NpyArray, max_pairs: usize) -> Result<RgbImage, BadAnnotation> {
    let Some(n) = annotation.annotation_pairs() else {
        return Err(BadAnnotation {
            shape: annotation.shape.clone(),
            why: "is not 5×N".into(),
        });
    };
    if n.checked_mul(5) != Some(annotation.data.len()) {
        return Err(BadAnnotation {
            shape: annotation.shape.clone(),
            why: format!("does not match its {} values", annotation.data.len()),
        });
    }
    let at = |row: usize, k: usize| annotation.data[row * n + k];
    // Coordinates are in [0, 1]; anything else (NaN, 1e9) is skipped: drawing a segment to
    // 1e9 px walked ~2³² pixels.
    let in_image = |k: usize| (0..4).all(|row| (0.0..=1.0).contains(&at(row, k)));
    let (w, h) = (image.width() as f32, image.height() as f32);
    let mut out = image.clone();
    let radius = ((w.max(h) / 160.0).round() as i32).max(2);
    let step = n.div_ceil(max_pairs.max(1)).max(1);
    let (red, blue, white) = (Rgb([230u8, 30, 30]), Rgb([30u8, 80, 240]), Rgb([255u8, 255, 255]));
    for k in (0..n).step_by(step).filter(|&k| in_image(k)) {
        let a = (at(1, k) * w - 0.5, at(0, k) * h - 0.5);
        let b = (at(3, k) * w - 0.5, at(2, k) * h - 0.5);
        // r = +1: A is farther.
        let (far, near) = if at(4, k) > 0.0 { (a, b) } else { (b, a) };
        draw_line_segment_mut(&mut out, far, near, white);
        for (p, colour) in [(far, blue), (near, red)] {
            draw_filled_circle_mut(&mut out, (p.0.round() as i32, p.1.round() as i32), radius + 1, white);
            draw_filled_circle_mut(&mut out, (p.0.round() as i32, p.1.round() as i32), radius, colour);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closer_is_red_and_farther_is_blue() {
        let img = RgbImage::from_pixel(100, 80, Rgb([0, 0, 0]));
        // A at (x 20, y 40) farther than B at (x 80, y 40).
        let ann = NpyArray {
            shape: vec![5, 1],
            data: vec![40.5 / 80.0, 20.5 / 100.0, 40.5 / 80.0, 80.5 / 100.0, 1.0],
        };
        let out = draw_pairs(&img, &ann, 10).expect("5×N");
        assert_eq!(out.get_pixel(20, 40), &Rgb([30, 80, 240]));
        assert_eq!(out.get_pixel(80, 40), &Rgb([230, 30, 30]));
        assert!(draw_pairs(
            &img,
            &NpyArray {
                shape: vec![4, 1],
                data: vec![0.0; 4]
            },
            10
        )
        .is_err());
    }

    /// Issue #12, findings 2 and 6: a shape that does not match the data indexed out of
    /// bounds, and coordinates near 1e9 walked ~2³² pixels.
    #[test]
    fn inconsistent_or_absurd_annotations_do_not_panic_or_hang() {
        let img = RgbImage::from_pixel(100, 80, Rgb([0, 0, 0]));
        let lying = NpyArray {
            shape: vec![5, 1 << 40],
            data: vec![0.5; 5],
        };
        assert!(draw_pairs(&img, &lying, 10).is_err());
        let far = NpyArray {
            shape: vec![5, 2],
            data: vec![1e9, 0.5, -1e9, 0.5, f32::NAN, 0.5, 1e9, 0.5, 1.0, 1.0],
        };
        let out = draw_pairs(&img, &far, 10).expect("drawn");
        assert_eq!(out.get_pixel(0, 0), &Rgb([0, 0, 0]));
    }
}
