//! `depthmine reconstruct`: match two images and reconstruct them in one call.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_export::{ply_bytes, ColmapModel, Colours};
use depthmine_geometry::{reconstruct_two_view, Match, Reconstruction, TwoViewError, TwoViewOptions, TwoViewReport};
use serde::Serialize;

use crate::commands::features_args::FeatureArgs;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;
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
    /// Also write the reconstruction as a COLMAP text model (cameras.txt, images.txt,
    /// points3D.txt) into this folder; `pycolmap.Reconstruction(DIR)` and COLMAP's GUI read it.
    #[arg(long, value_name = "DIR")]
    pub colmap: Option<PathBuf>,
    /// Also write the points, coloured from the first image, as a binary PLY.
    #[arg(long, value_name = "FILE.ply")]
    pub ply: Option<PathBuf>,
    /// The paper's pipeline after F: focal and pose from the focal search alone, without the
    /// (f, R, t) refinement on the matches near F (as `mine` does by default).
    #[arg(long)]
    pub no_pose_refinement: bool,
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

/// The COLMAP model and the PLY file asked for, coloured from the first image.
fn write_exports(args: &ReconstructArgs, r: &Reconstruction, matches: &[Match]) -> Result<()> {
    if args.colmap.is_none() && args.ply.is_none() {
        return Ok(());
    }
    let colours = image::open(&args.image1)
        .map_err(|e| CliError::bad_input(anyhow::anyhow!("{}: {e}", args.image1.display())))?
        .to_rgb8();
    let name = |p: &PathBuf| {
        p.file_name()
            .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
    };
    let (n1, n2) = (name(&args.image1), name(&args.image2));
    let colours = Colours {
        image: &colours,
        view: 0,
    };
    let model = ColmapModel::from_two_view(r, matches, [&n1, &n2], Some(colours))?;
    if let Some(dir) = &args.colmap {
        model.write_text(dir)?;
    }
    if let Some(path) = &args.ply {
        depthmine_dataset::write_atomically(path, &ply_bytes(&model.coloured_points()))?;
    }
    Ok(())
}

pub fn run(args: &ReconstructArgs) -> Result<ExitStatus> {
    let pair = args.features.match_images(&args.image1, &args.image2)?;
    let mut options = TwoViewOptions::default().with_seed(args.seed);
    options.refinement.enabled = !args.no_pose_refinement;
    let (two_view, inliers) = match reconstruct_two_view(&pair.matches, pair.size, &options) {
        Ok(r) => {
            write_exports(args, &r, &pair.matches)?;
            (TwoViewReport::from_reconstruction(&r, pair.matches.len()), r.inliers)
        }
        Err(TwoViewError::Rejected(why)) => (TwoViewReport::rejected(&why, pair.matches.len()), Vec::new()),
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
