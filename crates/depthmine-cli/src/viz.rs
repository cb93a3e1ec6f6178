//! Match drawings: the two frames side by side, inliers green, rejected matches red.

use std::path::Path;

use anyhow::{Context, Result};
use depthmine_geometry::Match;
use image::{Rgb, RgbImage};
use imageproc::drawing::draw_line_segment_mut;

const GREEN: Rgb<u8> = Rgb([40, 220, 60]);
const RED: Rgb<u8> = Rgb([230, 40, 40]);

pub fn draw_matches(path1: &Path, path2: &Path, matches: &[Match], inliers: &[usize], out: &Path) -> Result<()> {
    let open = |p: &Path| -> Result<RgbImage> {
        Ok(image::open(p)
            .with_context(|| format!("cannot read {}", p.display()))?
            .to_rgb8())
    };
    let (a, b) = (open(path1)?, open(path2)?);
    let (w, h) = (a.width(), a.height().max(b.height()));
    let mut canvas = RgbImage::new(a.width() + b.width(), h);
    image::imageops::replace(&mut canvas, &a, 0, 0);
    image::imageops::replace(&mut canvas, &b, i64::from(w), 0);
    let mut is_inlier = vec![false; matches.len()];
    for &i in inliers {
        is_inlier[i] = true;
    }
    // Rejected first, so inliers are drawn on top.
    for pass in [false, true] {
        for (m, _) in matches.iter().zip(&is_inlier).filter(|(_, &inl)| inl == pass) {
            let colour = if pass { GREEN } else { RED };
            let p1 = (m.point_in_image1.x as f32, m.point_in_image1.y as f32);
            let p2 = (m.point_in_image2.x as f32 + w as f32, m.point_in_image2.y as f32);
            draw_line_segment_mut(&mut canvas, p1, p2, colour);
        }
    }
    let mut png = std::io::Cursor::new(Vec::new());
    canvas
        .write_to(&mut png, image::ImageFormat::Png)
        .with_context(|| format!("cannot encode {}", out.display()))?;
    Ok(depthmine_dataset::write_atomically(out, png.get_ref())?)
}
