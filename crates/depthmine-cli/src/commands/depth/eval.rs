//! `depthmine depth eval`: WHDR on a DIW CSV or a YouTube3D index.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_depth::{device_named, evaluate, load_model};

use crate::commands::depth::read_samples;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct DepthEvalArgs {
    #[arg(long)]
    pub model: PathBuf,
    /// DIW CSV or YouTube3D index.
    #[arg(long)]
    pub test: PathBuf,
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Print {"whdr": …, "pairs": …}.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &DepthEvalArgs) -> Result<ExitStatus> {
    let device = device_named(&args.device, false).map_err(|e| CliError::bad_input(e.into()))?;
    let model = load_model(&args.model, &device).map_err(|e| CliError::bad_input(e.into()))?;
    let samples = read_samples(&args.test)?;
    let r = evaluate(&model.net, model.size, &samples, &device).map_err(|e| CliError::bad_input(e.into()))?;
    if args.json {
        print_line(&serde_json::to_string(
            &serde_json::json!({"whdr": r.whdr, "pairs": r.pairs, "images": samples.len()}),
        )?)?;
    } else {
        print_line(&format!(
            "WHDR {:.2} % on {} pairs of {} images ({})",
            r.whdr,
            r.pairs,
            samples.len(),
            args.test.display()
        ))?;
    }
    Ok(ExitStatus::Success)
}
