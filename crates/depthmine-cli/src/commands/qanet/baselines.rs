//! `depthmine qanet baselines`: how well the hand-made rankings order a set's reconstructions.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use depthmine_dataset::ReconstructionRecord;

use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct BaselinesArgs {
    /// A set written by `qanet build-set` (records with `gt_quality`).
    #[arg(long)]
    pub data: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Reads a JSON-lines set; a malformed record, one without GT quality, with no points or
/// with non-finite cues is an error naming its line.
pub fn read_set(path: &std::path::Path) -> Result<Vec<ReconstructionRecord>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut records = Vec::new();
    for (n, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let at = || format!("{}:{}", path.display(), n + 1);
        let r: ReconstructionRecord =
            serde_json::from_str(line).with_context(|| format!("{}: not a reconstruction record", at()))?;
        if let Some(problem) = r.cue_problem() {
            bail!("{}: record {problem}", at());
        }
        records.push(r);
    }
    if records.is_empty() {
        bail!("{}: no records", path.display());
    }
    Ok(records)
}

pub fn run(args: &BaselinesArgs) -> Result<ExitStatus> {
    let records = read_set(&args.data).map_err(CliError::bad_input)?;
    let quality: Vec<f64> = records
        .iter()
        .enumerate()
        .map(|(i, r)| {
            r.gt_quality
                .map(|q| q.mean)
                .with_context(|| format!("{}: record {} has no gt_quality", args.data.display(), i + 1))
        })
        .collect::<Result<_>>()
        .map_err(CliError::bad_input)?;
    let reports = depthmine_qanet::evaluate_baselines(&records, &quality);
    let first = &reports[0].1;
    if args.json {
        let v = serde_json::json!({
            "records": records.len(),
            "auc_upper": first.auc_upper,
            "auc_random": first.auc_random,
            "baselines": reports.iter().map(|(b, r)| (b.name().to_string(), serde_json::json!({"auc": r.auc, "gap_share": r.gap_share, "top10": r.top10, "top20": r.top20}))).collect::<serde_json::Map<_, _>>(),
        });
        print_line(&serde_json::to_string(&v)?)?;
    } else {
        let mut out = format!(
            "{} reconstructions; AUC upper bound {:.2} %, random {:.2} %\n\n| ranking | AUC % | gap share | top 10 % | top 20 % |\n|---|---|---|---|---|\n",
            records.len(),
            first.auc_upper,
            first.auc_random
        );
        for (b, r) in &reports {
            out.push_str(&format!(
                "| {} | {:.2} | {:.3} | {:.3} | {:.3} |\n",
                b.name(),
                r.auc,
                r.gap_share,
                r.top10,
                r.top20
            ));
        }
        print_line(out.trim_end())?;
    }
    Ok(ExitStatus::Success)
}
