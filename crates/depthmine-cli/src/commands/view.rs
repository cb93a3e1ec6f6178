//! `depthmine view`: one mined image with its relative-depth pairs drawn.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use depthmine_dataset::read_npy_f32;
use depthmine_mine::draw_pairs;

use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct ViewArgs {
    /// A mined image (`images/<video>/<frame>.jpg`) or its annotation (`annotations/<video>/<frame>.npy`).
    pub path: PathBuf,
    /// Output image (PNG or JPEG by extension).
    #[arg(long)]
    pub out: PathBuf,
    /// Draw at most this many pairs.
    #[arg(long, default_value_t = 100)]
    pub max_pairs: usize,
}

/// The (image, annotation) pair of a dataset path, by the layout's naming.
fn counterpart(path: &Path) -> Option<(PathBuf, PathBuf)> {
    let s = path.to_string_lossy();
    let swap = |from: &str, to: &str, ext: &str| -> Option<PathBuf> {
        let i = s.rfind(from)?;
        let mut t = format!("{}{}{}", &s[..i], to, &s[i + from.len()..]);
        let dot = t.rfind('.')?;
        t.truncate(dot);
        t.push_str(ext);
        Some(PathBuf::from(t))
    };
    match path.extension()?.to_str()? {
        "npy" => Some((swap("annotations/", "images/", ".jpg")?, path.to_path_buf())),
        _ => Some((path.to_path_buf(), swap("images/", "annotations/", ".npy")?)),
    }
}

pub fn run(args: &ViewArgs) -> Result<ExitStatus> {
    let (image_path, annotation_path) = counterpart(&args.path)
        .with_context(|| {
            format!(
                "{}: not an images/…jpg or annotations/….npy path of a dataset",
                args.path.display()
            )
        })
        .map_err(CliError::bad_input)?;
    let image = image::open(&image_path)
        .with_context(|| format!("cannot read the image {}", image_path.display()))
        .map_err(CliError::bad_input)?
        .to_rgb8();
    let annotation = read_npy_f32(&annotation_path).map_err(|e| CliError::bad_input(e.into()))?;
    let drawn = draw_pairs(&image, &annotation, args.max_pairs)
        .map_err(|e| CliError::bad_input(anyhow::anyhow!("{}: {e}", annotation_path.display())))?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    let format = image::ImageFormat::from_path(&args.out).unwrap_or(image::ImageFormat::Png);
    drawn.write_to(&mut bytes, format)?;
    depthmine_dataset::write_atomically(&args.out, bytes.get_ref())?;
    print_line(&format!(
        "{} pairs of {} drawn -> {}",
        annotation.shape.get(1).copied().unwrap_or(0).min(args.max_pairs),
        image_path.display(),
        args.out.display()
    ))?;
    Ok(ExitStatus::Success)
}
