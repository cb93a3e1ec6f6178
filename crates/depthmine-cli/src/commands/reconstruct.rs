//! `depthmine reconstruct`: match two images and reconstruct them in one call.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_geometry::{reconstruct_two_view, TwoViewError, TwoViewOptions};
use serde::Serialize;

use crate::commands::features_args::FeatureArgs;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;
use crate::two_view_report::TwoViewReport;
use crate::viz::draw_matches;

#[derive(Debug, Args)]
pub struct ReconstructArgs {
    pub image1: PathBuf,
    pub image2: PathBuf,
    /// RANSAC seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object (the `two-view` document plus `num_keypoints`) instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Draw the two frames side by side with inlier matches in green, rejected ones in red.
    #[arg(long, value_name = "OUT.png")]
    pub viz: Option<PathBuf>,
    #[command(flatten)]
    pub features: FeatureArgs,
}

#[derive(Serialize)]
struct ReconstructReport {
    num_keypoints: [usize; 2],
    features_ms: f64,
    matching_ms: f64,
    #[serde(flatten)]
    two_view: TwoViewReport,
}

pub fn run(args: &ReconstructArgs) -> Result<ExitStatus> {
    let pair = args.features.match_images(&args.image1, &args.image2)?;
    let options = TwoViewOptions::default().with_seed(args.seed);
    let (two_view, inliers) = match reconstruct_two_view(&pair.matches, pair.size, &options) {
        Ok(r) => (TwoViewReport::from_reconstruction(&r, pair.matches.len()), r.inliers),
        Err(TwoViewError::Rejected(why)) => (
            TwoViewReport::Rejected {
                num_matches: pair.matches.len(),
                reason: why.to_string(),
                reason_code: why.code().into(),
            },
            Vec::new(),
        ),
        Err(TwoViewError::Input(e)) => return Err(CliError::bad_input(anyhow::anyhow!(e)).into()),
    };
    if let Some(out) = &args.viz {
        draw_matches(&args.image1, &args.image2, &pair.matches, &inliers, out)?;
    }
    let report = ReconstructReport {
        num_keypoints: pair.num_keypoints,
        features_ms: pair.features_ms,
        matching_ms: pair.matching_ms,
        two_view,
    };
    if args.json {
        print_line(&serde_json::to_string(&report)?)?;
    } else {
        print_line(&format!(
            "{} + {} keypoints, {} matches (features {:.1} ms, matching {:.1} ms)\n{}",
            report.num_keypoints[0],
            report.num_keypoints[1],
            pair.matches.len(),
            report.features_ms,
            report.matching_ms,
            report.two_view.summary()
        ))?;
    }
    Ok(ExitStatus::Success)
}
