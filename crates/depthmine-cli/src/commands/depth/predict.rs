//! `depthmine depth predict`: one photo → a colour-mapped depth image (near warm, far cool).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use depthmine_depth::{device_named, load_model, predict};
use image::{Rgb, RgbImage};

use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct PredictArgs {
    #[arg(long)]
    pub model: PathBuf,
    pub image: PathBuf,
    /// Output PNG, at the photo's size.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value = "cpu")]
    pub device: String,
}

/// A perceptually ordered colour ramp: 0 → dark red (near), 1 → dark blue (far).
fn colour(t: f32) -> Rgb<u8> {
    const STOPS: [[f32; 3]; 5] = [
        [128., 0., 38.],
        [244., 109., 67.],
        [255., 255., 191.],
        [116., 173., 209.],
        [49., 54., 149.],
    ];
    let x = t.clamp(0.0, 1.0) * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f32;
    let c = |k: usize| (STOPS[i][k] * (1.0 - f) + STOPS[i + 1][k] * f) as u8;
    Rgb([c(0), c(1), c(2)])
}

pub fn run(args: &PredictArgs) -> Result<ExitStatus> {
    let device = device_named(&args.device, false).map_err(|e| CliError::bad_input(e.into()))?;
    let model = load_model(&args.model, &device).map_err(|e| CliError::bad_input(e.into()))?;
    let photo = image::open(&args.image)
        .with_context(|| format!("cannot read the image {}", args.image.display()))
        .map_err(CliError::bad_input)?
        .to_rgb8();
    let map = predict(&model, &photo, &device)?;
    let (depth, w, h) = (&map.depth, map.size.width, map.size.height);
    // The network's output is only ordinal: map its 2nd–98th percentiles to the ramp.
    let mut sorted = depth.to_vec();
    sorted.sort_by(f32::total_cmp);
    let (lo, hi) = (sorted[sorted.len() / 50], sorted[sorted.len() - 1 - sorted.len() / 50]);
    let span = (hi - lo).max(1e-6);
    let small = RgbImage::from_fn(w as u32, h as u32, |x, y| {
        colour((depth[y as usize * w + x as usize] - lo) / span)
    });
    let out = image::imageops::resize(
        &small,
        photo.width(),
        photo.height(),
        image::imageops::FilterType::Triangle,
    );
    let mut bytes = std::io::Cursor::new(Vec::new());
    out.write_to(&mut bytes, image::ImageFormat::Png)?;
    depthmine_dataset::write_atomically(&args.out, bytes.get_ref())?;
    print_line(&format!("depth of {} -> {}", args.image.display(), args.out.display()))?;
    Ok(ExitStatus::Success)
}
