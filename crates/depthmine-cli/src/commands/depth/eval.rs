//! `depthmine depth eval`: WHDR on a DIW CSV or a YouTube3D index, always beside the WHDR of
//! the trivial rules on the same pairs (the lower point is closer; a coin flip).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_depth::{device_named, evaluate, load_model, rule_whdr, DepthRule};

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
    /// Print {"whdr": …, "pairs": …, "images": …, "rules": {"lower_is_closer": …, "random": …}}.
    #[arg(long)]
    pub json: bool,
    /// Seed of the random rule.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn run(args: &DepthEvalArgs) -> Result<ExitStatus> {
    let device = device_named(&args.device, false).map_err(|e| CliError::bad_input(e.into()))?;
    let model = load_model(&args.model, &device).map_err(|e| CliError::bad_input(e.into()))?;
    let samples = read_samples(&args.test)?;
    let r = evaluate(&model.net, model.size, &samples, &device).map_err(|e| CliError::bad_input(e.into()))?;
    let rules: Vec<(DepthRule, f64)> = DepthRule::ALL
        .iter()
        .map(|&rule| (rule, rule_whdr(&samples, rule, args.seed).whdr))
        .collect();
    if args.json {
        let rules: serde_json::Map<String, serde_json::Value> = rules
            .iter()
            .map(|(rule, w)| (rule.name().to_string(), (*w).into()))
            .collect();
        print_line(&serde_json::to_string(
            &serde_json::json!({"whdr": r.whdr, "pairs": r.pairs, "images": samples.len(), "rules": rules}),
        )?)?;
    } else {
        print_line(&format!(
            "WHDR {:.2} % on {} pairs of {} images ({})",
            r.whdr,
            r.pairs,
            samples.len(),
            args.test.display()
        ))?;
        for (rule, w) in &rules {
            print_line(&format!("  rule {}: WHDR {w:.2} % on the same pairs", rule.name()))?;
        }
    }
    Ok(ExitStatus::Success)
}
