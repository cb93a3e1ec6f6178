//! `depthmine two-view`: reconstruct two views from a matches file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use depthmine_geometry::{reconstruct_two_view, OutlierPolicy, TwoViewError, TwoViewOptions, TwoViewReport};

use crate::exit::{CliError, ExitStatus};
use crate::matches_io::read_matches;
use crate::output::print_line;
use depthmine_geometry::MatchesFile;

/// The bundled example: a seeded synthetic scene (see `examples/README.md` for the command that made it).
const EXAMPLE_MATCHES: &str = include_str!("../../../../examples/two_view_matches.json");

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PolicyArg {
    /// Keep the outlier-free subset (fixed-point inlier set).
    Subset,
    /// Reject the pair unless every match is an inlier.
    Strict,
}

#[derive(Debug, Args)]
pub struct TwoViewArgs {
    /// Matches file {"width", "height", "matches": [[x1, y1, x2, y2], ...]}; the bundled example if omitted.
    #[arg(long, value_name = "M.json")]
    pub matches: Option<PathBuf>,
    /// Outlier policy.
    #[arg(long, value_enum, default_value = "subset")]
    pub policy: PolicyArg,
    /// RANSAC seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Sampson threshold of the fundamental matrix, px.
    #[arg(long, default_value_t = 1.0)]
    pub threshold_px: f64,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// The paper's pipeline after F: focal and pose from the focal search alone, without the
    /// (f, R, t) refinement on the matches near F (as `mine` does by default).
    #[arg(long)]
    pub no_pose_refinement: bool,
}

pub fn run(args: &TwoViewArgs) -> Result<ExitStatus> {
    let file = match &args.matches {
        Some(path) => read_matches(path).map_err(CliError::bad_input)?,
        None => {
            tracing::info!("no --matches given: using the bundled example (a synthetic 640×480 scene)");
            MatchesFile::parse(EXAMPLE_MATCHES).context("bundled example")?
        }
    };
    let mut options = TwoViewOptions::default().with_seed(args.seed);
    options.fundamental.outlier_policy = match args.policy {
        PolicyArg::Subset => OutlierPolicy::Subset,
        PolicyArg::Strict => OutlierPolicy::Strict,
    };
    options.fundamental.ransac.threshold = args.threshold_px;
    options.refinement.enabled = !args.no_pose_refinement;
    let matches = file.to_matches();
    let report = match reconstruct_two_view(&matches, file.size(), &options) {
        Ok(recon) => TwoViewReport::from_reconstruction(&recon, matches.len()),
        Err(TwoViewError::Rejected(why)) => TwoViewReport::rejected(&why, matches.len()),
        Err(TwoViewError::Input(e)) => return Err(CliError::bad_input(anyhow::anyhow!(e)).into()),
    };
    if args.json {
        print_line(&serde_json::to_string(&report)?)?;
    } else {
        print_line(&report.summary())?;
    }
    Ok(ExitStatus::Success)
}
