//! `depthmine qanet score`: every record of a set with its QANet score added (`qanet_score`).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_qanet::default_device;

use crate::commands::qanet::baselines::read_set;
use crate::commands::qanet::eval::load_model;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct ScoreArgs {
    /// Model file; the shipped model if omitted.
    #[arg(long)]
    pub model: Option<PathBuf>,
    #[arg(long)]
    pub data: PathBuf,
    /// Output JSON-lines file (written atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Score each record on at most this many of its points (evenly spaced in canonical
    /// order): 32 is 10× faster than 512 for −0.6 AUC (docs/benchmarks.md).
    #[arg(long, default_value_t = depthmine_qanet::MAX_POINTS)]
    pub max_points: usize,
}

pub fn run(args: &ScoreArgs) -> Result<ExitStatus> {
    let device = default_device(false);
    let model = load_model(args.model.as_ref(), &device)?;
    let records = read_set(&args.data).map_err(CliError::bad_input)?;
    let t = std::time::Instant::now();
    let scores = model.score_records_capped(&records, args.max_points.max(1));
    let secs = t.elapsed().as_secs_f64();
    let mut text = String::new();
    for (r, s) in records.iter().zip(&scores) {
        let mut v = serde_json::to_value(r)?;
        v["qanet_score"] = serde_json::json!(s);
        text.push_str(&serde_json::to_string(&v)?);
        text.push('\n');
    }
    depthmine_dataset::write_atomically(&args.out, text.as_bytes())?;
    print_line(&format!(
        "scored {} reconstructions in {secs:.2} s ({:.0}/s) -> {}",
        records.len(),
        records.len() as f64 / secs.max(1e-9),
        args.out.display()
    ))?;
    Ok(ExitStatus::Success)
}
