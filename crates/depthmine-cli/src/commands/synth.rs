//! `depthmine synth`: a synthetic RGB-D video in the TUM layout.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use depthmine_synth::{load_photos, write_sequence, Scenario, SynthOptions};

use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Output folder (must not exist or be empty; written under a temporary name, then renamed).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Frame size WxH.
    #[arg(long, default_value = "320x240")]
    pub size: String,
    /// general, forward, sideways, pure_rotation, tiny_baseline, moving_objects,
    /// large_moving_object, low_texture, repetitive_texture, photometric; drawn from the seed if omitted.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Folder of photographs used as textures (besides procedural ones); none if omitted.
    #[arg(long)]
    pub textures: Option<PathBuf>,
    /// Radial lens distortion: each sequence draws k1 in ±this (ray = m·(1 + k1·|m|²) for the
    /// normalised pixel m; positive is barrel). 0 = pinhole; at most 0.3, and folding corners are refused.
    #[arg(long, default_value_t = 0.0, value_name = "K1_MAX")]
    pub distortion: f64,
    /// Rolling shutter: each sequence draws a top-to-bottom readout time in [0, this] frame
    /// intervals (the middle row at the frame's time and pose). 0 = global shutter; at most 1.
    #[arg(long, default_value_t = 0.0, value_name = "FRAMES")]
    pub rolling_shutter: f64,
    /// Camera held off level: each sequence draws a fixed pitch in ±this and a roll in ±half
    /// of it, degrees, on top of its path (which keeps the camera level). 0 = level; at most 45.
    #[arg(long, default_value_t = 0.0, value_name = "DEG")]
    pub tilt: f64,
}

pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X', '×'])
        .with_context(|| format!("size {s:?} is not WxH"))?;
    Ok((
        w.trim().parse().with_context(|| format!("bad width in {s:?}"))?,
        h.trim().parse().with_context(|| format!("bad height in {s:?}"))?,
    ))
}

fn lens_note(lens: &depthmine_synth::Lens, tilt: &depthmine_synth::Tilt) -> String {
    let mut note = String::new();
    if lens.k1 != 0.0 {
        note.push_str(&format!(", distortion k1 {:+.3}", lens.k1));
    }
    if lens.is_rolling() {
        note.push_str(&format!(", rolling shutter {:.2} frames", lens.readout_frames));
    }
    if !tilt.is_level() {
        note.push_str(&format!(
            ", pitch {:+.1}° roll {:+.1}°",
            tilt.pitch_rad.to_degrees(),
            tilt.roll_rad.to_degrees()
        ));
    }
    note
}

pub fn run(args: &SynthArgs) -> Result<ExitStatus> {
    let (width, height) = parse_size(&args.size).map_err(CliError::bad_input)?;
    let scenario = match &args.scenario {
        None => None,
        Some(name) => match Scenario::from_name(name) {
            Some(s) => Some(s),
            None => bail!(CliError::bad_input(anyhow::anyhow!(
                "unknown scenario {name:?}; one of {}",
                Scenario::ALL.iter().map(|s| s.name()).collect::<Vec<_>>().join(", ")
            ))),
        },
    };
    let photos = match &args.textures {
        Some(dir) => load_photos(dir)?,
        None => Vec::new(),
    };
    let options = SynthOptions {
        seed: args.seed,
        frames: args.frames,
        width,
        height,
        scenario,
        distortion_k1_max: args.distortion,
        readout_max_frames: args.rolling_shutter,
        tilt_max_deg: args.tilt,
        ..Default::default()
    };
    let t = Instant::now();
    let summary = write_sequence(&args.out, &options, &photos).map_err(|e| match e {
        depthmine_synth::SynthError::InvalidOptions(_) | depthmine_synth::SynthError::OutputExists(_) => {
            CliError::bad_input(e.into()).into()
        }
        other => anyhow::Error::from(other),
    })?;
    let secs = t.elapsed().as_secs_f64();
    print_line(&format!(
        "wrote {} frames ({}×{}, {}, HFOV {:.1}°, {} moving objects{}) to {} in {:.2} s ({:.1} frames/s)",
        summary.frames,
        width,
        height,
        summary.scenario.name(),
        summary.hfov_deg,
        summary.moving_objects,
        lens_note(&summary.lens, &summary.tilt),
        args.out.display(),
        secs,
        summary.frames as f64 / secs
    ))?;
    Ok(ExitStatus::Success)
}
