//! `depthmine qanet eval`: a model's quality-ranking AUC beside the upper bound, random and
//! the hand-made rankings.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_qanet::{baseline_scores, default_device, evaluate_ranking, score, Baseline, RecordCues};

use crate::commands::qanet::baselines::read_set;
use crate::commands::qanet::train::MAX_POINTS;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct EvalArgs {
    #[arg(long)]
    pub model: PathBuf,
    #[arg(long)]
    pub data: PathBuf,
    /// One JSON object: auc, auc_upper, auc_random, gap_share, top10, top20, baselines.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &EvalArgs) -> Result<ExitStatus> {
    let device = default_device(false);
    let model = depthmine_qanet::model_file::load(&args.model, &device).map_err(|e| CliError::bad_input(e.into()))?;
    let records: Vec<_> = read_set(&args.data)
        .map_err(CliError::bad_input)?
        .into_iter()
        .filter(|r| r.gt_quality.is_some())
        .collect();
    let quality: Vec<f64> = records.iter().filter_map(|r| r.gt_quality.map(|q| q.mean)).collect();
    let cues: Vec<RecordCues> = records.iter().map(|r| RecordCues::from_record(r, MAX_POINTS)).collect();
    let r = evaluate_ranking(
        &score(&model.model, &cues, &model.standardization, &model.ablation, &device),
        &quality,
    );
    let baselines: Vec<(Baseline, f64)> = Baseline::ALL
        .iter()
        .map(|&b| (b, evaluate_ranking(&baseline_scores(&records, b), &quality).auc))
        .collect();
    if args.json {
        let v = serde_json::json!({
            "records": records.len(), "auc": r.auc, "auc_upper": r.auc_upper, "auc_random": r.auc_random,
            "gap_share": r.gap_share, "top10": r.top10, "top20": r.top20,
            "baselines": baselines.iter().map(|(b, a)| (b.name().to_string(), serde_json::json!(a))).collect::<serde_json::Map<_, _>>(),
        });
        print_line(&serde_json::to_string(&v)?)?;
    } else {
        let mut out = format!(
            "{} reconstructions: QANet AUC {:.2} % (upper {:.2}, random {:.2}; {:.3} of the gap), top 10 % {:.3}, top 20 % {:.3}\n",
            records.len(),
            r.auc,
            r.auc_upper,
            r.auc_random,
            r.gap_share,
            r.top10,
            r.top20
        );
        for (b, a) in &baselines {
            out.push_str(&format!("  {:<28} {a:.2} %\n", b.name()));
        }
        print_line(out.trim_end())?;
    }
    Ok(ExitStatus::Success)
}
