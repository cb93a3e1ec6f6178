//! `depthmine match`: SIFT features of two images, matched, written as a matches file.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_geometry::{MatchesFile, MIN_MATCHES};

use crate::commands::features_args::FeatureArgs;
use crate::exit::ExitStatus;
use crate::matches_io::write_matches;

#[derive(Debug, Args)]
pub struct MatchArgs {
    /// First image (PNG, JPEG, PGM/PPM, TIFF; 8 or 16 bit).
    pub image1: PathBuf,
    /// Second image, same size.
    pub image2: PathBuf,
    /// Where to write the matches file (atomically).
    #[arg(long, value_name = "M.json")]
    pub out: PathBuf,
    #[command(flatten)]
    pub features: FeatureArgs,
}

pub fn run(args: &MatchArgs) -> Result<ExitStatus> {
    let pair = args.features.match_images(&args.image1, &args.image2)?;
    write_matches(&args.out, &MatchesFile::from_matches(pair.size, &pair.matches))?;
    if pair.matches.len() < MIN_MATCHES {
        tracing::warn!(
            "only {} matches: too few for a two-view reconstruction (at least {MIN_MATCHES})",
            pair.matches.len()
        );
    }
    tracing::info!(
        "{} + {} keypoints, {} matches (features {:.1} ms, matching {:.1} ms) -> {}",
        pair.num_keypoints[0],
        pair.num_keypoints[1],
        pair.matches.len(),
        pair.features_ms,
        pair.matching_ms,
        args.out.display()
    );
    Ok(ExitStatus::Success)
}
