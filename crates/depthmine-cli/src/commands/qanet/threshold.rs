//! `depthmine qanet threshold`: τ for `mine` from a validation set with GT quality.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_qanet::{choose_threshold, default_device};

use crate::commands::qanet::eval::{load_model, read_set_with_quality};
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct ThresholdArgs {
    /// Model file; the shipped model if omitted.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Validation set (records with GT quality; not the model's training or test data).
    #[arg(long)]
    pub data: PathBuf,
    /// Mean GT quality the kept reconstructions must reach.
    #[arg(long, default_value_t = 0.9)]
    pub min_mean_quality: f64,
}

pub fn run(args: &ThresholdArgs) -> Result<ExitStatus> {
    let device = default_device(false);
    let model = load_model(args.model.as_ref(), &device)?;
    let (records, quality) = read_set_with_quality(&args.data)?;
    let scores = model.score_records(&records);
    let choice = choose_threshold(&scores, &quality, args.min_mean_quality).ok_or_else(|| {
        CliError::bad_input(anyhow::anyhow!(
            "{}: no threshold reaches a mean GT quality of {} ({} records)",
            args.data.display(),
            args.min_mean_quality,
            records.len()
        ))
    })?;
    print_line(&serde_json::to_string(&serde_json::json!({
        "threshold": choice.threshold,
        "kept_fraction": choice.kept_fraction,
        "mean_quality_kept": choice.mean_quality,
        "mean_quality_all": quality.iter().sum::<f64>() / quality.len().max(1) as f64,
        "records": records.len(),
        "min_mean_quality": args.min_mean_quality,
    }))?)?;
    Ok(ExitStatus::Success)
}
