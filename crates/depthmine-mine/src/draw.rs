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

/// One pair to draw, in pixels of the image it is drawn on (pixel centres at integers).
#[derive(Debug, Clone, Copy, PartialEq)]
struct DrawnPair {
    far: (f32, f32),
    near: (f32, f32),
}

/// At most `max_pairs` pairs of a 5×N annotation, spread evenly over it, in pixels of a
/// `width`×`height` image. Errors when the array is not 5×N.
fn pairs_to_draw(
    annotation: &NpyArray,
    width: u32,
    height: u32,
    max_pairs: usize,
) -> Result<Vec<DrawnPair>, BadAnnotation> {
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
    let (w, h) = (width as f32, height as f32);
    let step = n.div_ceil(max_pairs.max(1)).max(1);
    Ok((0..n)
        .step_by(step)
        .filter(|&k| in_image(k))
        .map(|k| {
            let a = (at(1, k) * w - 0.5, at(0, k) * h - 0.5);
            let b = (at(3, k) * w - 0.5, at(2, k) * h - 0.5);
            // r = +1: A is farther.
            let (far, near) = if at(4, k) > 0.0 { (a, b) } else { (b, a) };
            DrawnPair { far, near }
        })
        .collect())
}

/// The radius of a drawn point, pixels of a `width`×`height` image.
fn point_radius_px(width: u32, height: u32) -> i32 {
    ((width.max(height) as f32 / 160.0).round() as i32).max(2)
}

const RED: [u8; 3] = [230, 30, 30];
const BLUE: [u8; 3] = [30, 80, 240];

/// `image` with at most `max_pairs` pairs of a 5×N annotation (y_A, x_A, y_B, x_B, r; [0, 1]
/// coordinates) drawn on it. Errors when the array is not 5×N.
pub fn draw_pairs(image: &RgbImage, annotation: &NpyArray, max_pairs: usize) -> Result<RgbImage, BadAnnotation> {
    let pairs = pairs_to_draw(annotation, image.width(), image.height(), max_pairs)?;
    let mut out = image.clone();
    let radius = point_radius_px(image.width(), image.height());
    let white = Rgb([255u8, 255, 255]);
    for p in pairs {
        draw_line_segment_mut(&mut out, p.far, p.near, white);
        for (q, colour) in [(p.far, Rgb(BLUE)), (p.near, Rgb(RED))] {
            let centre = (q.0.round() as i32, q.1.round() as i32);
            draw_filled_circle_mut(&mut out, centre, radius + 1, white);
            draw_filled_circle_mut(&mut out, centre, radius, colour);
        }
    }
    Ok(out)
}

/// An inline SVG element that shows the image at `href` (`width`×`height` pixels) scaled to
/// `display_width_css` CSS pixels, with at most `max_pairs` pairs of a 5×N annotation drawn
/// over it as [`draw_pairs`] draws them. The browser scales the image, so nothing is decoded
/// or encoded. `href` must be escaped for an XML attribute. Errors when the array is not 5×N.
pub fn pairs_svg(
    href: &str,
    width: u32,
    height: u32,
    annotation: &NpyArray,
    max_pairs: usize,
    display_width_css: u32,
) -> Result<String, BadAnnotation> {
    use std::fmt::Write as _;
    let pairs = pairs_to_draw(annotation, width, height, max_pairs)?;
    let hex = |c: [u8; 3]| format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
    // Pixel centres sit at integers in `pairs_to_draw`; SVG's user space puts them at +0.5.
    let (w, h) = (width.max(1), height.max(1));
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {w} {h}\" width=\"{display_width_css}\" \
         height=\"{}\"><image href=\"{href}\" width=\"{w}\" height=\"{h}\"/><path stroke=\"#fff\" fill=\"none\" d=\"",
        (u64::from(display_width_css) * u64::from(h)).div_ceil(u64::from(w)),
    );
    for p in &pairs {
        let _ = write!(
            svg,
            "M{:.1} {:.1}L{:.1} {:.1}",
            p.far.0 + 0.5,
            p.far.1 + 0.5,
            p.near.0 + 0.5,
            p.near.1 + 0.5
        );
    }
    svg.push_str("\"/>");
    let radius = point_radius_px(width, height);
    for (colour, end) in [(BLUE, 0), (RED, 1)] {
        let _ = write!(svg, "<g fill=\"{}\" stroke=\"#fff\">", hex(colour));
        for p in &pairs {
            let q = if end == 0 { p.far } else { p.near };
            let _ = write!(
                svg,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{radius}\"/>",
                q.0 + 0.5,
                q.1 + 0.5
            );
        }
        svg.push_str("</g>");
    }
    svg.push_str("</svg>");
    Ok(svg)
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

    /// The SVG overlay puts the same points where `draw_pairs` paints them: the farther point
    /// in the blue group, the closer in the red one, at pixel centres (+0.5 in SVG's space),
    /// and leaves out what `draw_pairs` leaves out.
    #[test]
    fn svg_overlay_draws_what_the_raster_draws() {
        let ann = NpyArray {
            shape: vec![5, 2],
            // Pair 0: A (x 20, y 40) farther than B (x 80, y 40); pair 1 off the image.
            data: vec![
                40.5 / 80.0,
                0.5,
                20.5 / 100.0,
                1e9,
                40.5 / 80.0,
                0.5,
                80.5 / 100.0,
                0.5,
                1.0,
                1.0,
            ],
        };
        let svg = pairs_svg("images/a%20b.jpg", 100, 80, &ann, 10, 280).expect("5×N");
        assert!(svg.starts_with("<svg ") && svg.ends_with("</svg>"), "{svg}");
        assert!(
            svg.contains("viewBox=\"0 0 100 80\" width=\"280\" height=\"224\""),
            "{svg}"
        );
        assert!(
            svg.contains("<image href=\"images/a%20b.jpg\" width=\"100\" height=\"80\"/>"),
            "{svg}"
        );
        let blue = &svg[svg.find("#1e50f0").expect("blue group")..];
        let red = &svg[svg.find("#e61e1e").expect("red group")..];
        assert!(blue.contains("<circle cx=\"20.5\" cy=\"40.5\""), "{svg}");
        assert!(red.contains("<circle cx=\"80.5\" cy=\"40.5\""), "{svg}");
        assert_eq!(
            svg.matches("<circle ").count(),
            2,
            "the off-image pair is left out: {svg}"
        );
        assert!(svg.contains("d=\"M20.5 40.5L80.5 40.5\""), "{svg}");
        let raster = draw_pairs(&RgbImage::new(100, 80), &ann, 10).expect("5×N");
        assert_eq!(raster.get_pixel(20, 40), &Rgb(BLUE));
        assert!(pairs_svg(
            "x.jpg",
            100,
            80,
            &NpyArray {
                shape: vec![4, 1],
                data: vec![0.0; 4]
            },
            10,
            280
        )
        .is_err());
    }
}
