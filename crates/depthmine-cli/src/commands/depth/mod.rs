//! `depthmine depth …`: train, evaluate and run the single-image depth network.

use std::path::Path;

use clap::Subcommand;
use depthmine_depth::{read_diw_csv, read_youtube3d_index, Sample};

use crate::exit::CliError;

pub mod eval;
pub mod predict;
pub mod train;

#[derive(Debug, Subcommand)]
pub enum DepthCommand {
    /// Train the hourglass on YouTube3D-format datasets (index.csv + .npy, as `mine` writes them).
    Train(train::DepthTrainArgs),
    /// WHDR of a model on a DIW CSV or a YouTube3D index.
    Eval(eval::DepthEvalArgs),
    /// A colour-mapped depth image of one photo.
    Predict(predict::PredictArgs),
}

pub fn run(command: &DepthCommand) -> anyhow::Result<crate::exit::ExitStatus> {
    match command {
        DepthCommand::Train(args) => train::run(args),
        DepthCommand::Eval(args) => eval::run(args),
        DepthCommand::Predict(args) => predict::run(args),
    }
}

/// Samples of a DIW CSV (an image line without commas first) or a YouTube3D index.
pub fn read_samples(path: &Path) -> anyhow::Result<Vec<Sample>> {
    let text =
        std::fs::read_to_string(path).map_err(|e| CliError::bad_input(anyhow::anyhow!("{}: {e}", path.display())))?;
    let first = text.lines().map(str::trim).find(|l| !l.is_empty()).unwrap_or("");
    let samples = if first.contains(',') {
        read_youtube3d_index(path)
    } else {
        read_diw_csv(path)
    };
    samples.map_err(|e| CliError::bad_input(e.into()).into())
}
