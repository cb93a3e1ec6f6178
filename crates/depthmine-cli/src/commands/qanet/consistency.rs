//! `depthmine qanet consistency`: each reconstruction's agreement with the other
//! reconstructions of its frames (no GT needed), and — where the set has GT quality — how well
//! that predicts it: Spearman correlations and AUC beside QANet, their rank fusion and the
//! hand-made rankings, on the reconstructions that have a partner.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use depthmine_dataset::ReconstructionRecord;
use depthmine_qanet::{
    cross_reconstruction_consistency, default_device, evaluate_ranking, fused_rank_keys, spearman, Baseline,
    Consistency, ConsistencyOptions,
};

use crate::commands::qanet::baselines::read_set;
use crate::commands::qanet::eval::load_model;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct ConsistencyArgs {
    /// A set of records (`qanet build-set` output; GT quality optional).
    #[arg(long)]
    pub data: PathBuf,
    /// Model file for the QANet column; the shipped model if omitted.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Depth ratio below which a keypoint pair has no order.
    #[arg(long, default_value_t = ConsistencyOptions::default().min_depth_ratio)]
    pub depth_ratio: f64,
    /// One JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write one JSON line per record, in input order (written atomically): its index,
    /// QANet score, agreement (null without a partner), compared keypoint pairs, partners and
    /// GT quality (null without GT).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One JSON line per record: what `--out` writes.
fn write_per_record(
    path: &Path,
    records: &[ReconstructionRecord],
    consistency: &[Option<Consistency>],
    scores: &[f64],
) -> Result<()> {
    let mut text = String::new();
    for (i, (r, c)) in records.iter().zip(consistency).enumerate() {
        let line = serde_json::json!({
            "record": i,
            "qanet_score": scores[i],
            "agreement": c.map(|c| c.agreement),
            "compared_pairs": c.map_or(0, |c| c.compared_pairs),
            "partners": c.map_or(0, |c| c.partners),
            "gt_quality": r.gt_quality.map(|q| q.mean),
        });
        text.push_str(&serde_json::to_string(&line)?);
        text.push('\n');
    }
    depthmine_dataset::write_atomically(path, text.as_bytes())?;
    Ok(())
}

pub fn run(args: &ConsistencyArgs) -> Result<ExitStatus> {
    let records = read_set(&args.data).map_err(CliError::bad_input)?;
    let options = ConsistencyOptions {
        min_depth_ratio: args.depth_ratio,
        ..ConsistencyOptions::default()
    };
    let consistency = cross_reconstruction_consistency(&records, &options);
    let with: Vec<usize> = (0..records.len()).filter(|&i| consistency[i].is_some()).collect();
    let agreement: Vec<f64> = with
        .iter()
        .filter_map(|&i| consistency[i].map(|c| c.agreement))
        .collect();
    let mean_agreement = if agreement.is_empty() {
        f64::NAN
    } else {
        agreement.iter().sum::<f64>() / agreement.len() as f64
    };
    let device = default_device(false);
    let model = load_model(args.model.as_ref(), &device)?;
    // The GT comparison: reconstructions with a partner and a GT quality.
    let judged: Vec<usize> = with
        .iter()
        .copied()
        .filter(|&i| records[i].gt_quality.is_some())
        .collect();
    let subset: Vec<_> = judged.iter().map(|&i| records[i].clone()).collect();
    let quality: Vec<f64> = subset.iter().filter_map(|r| r.gt_quality.map(|q| q.mean)).collect();
    let cons: Vec<f64> = judged
        .iter()
        .filter_map(|&i| consistency[i].map(|c| c.agreement))
        .collect();
    // Scored once, all of them: a record's score does not depend on the others in its batch
    // (tested in depthmine-qanet), so the judged ones' scores are picked from these.
    let scores = model.score_records(&records);
    let qanet: Vec<f64> = judged.iter().map(|&i| scores[i]).collect();
    if let Some(path) = &args.out {
        write_per_record(path, &records, &consistency, &scores)?;
    }
    // The miner's `--rank-by fused` key (every judged record has an agreement here).
    let fused = fused_rank_keys(&qanet, &cons.iter().map(|&c| Some(c)).collect::<Vec<_>>());
    let mut v = serde_json::json!({
        "records": records.len(),
        "with_partner": with.len(),
        "mean_agreement": mean_agreement,
        "judged": judged.len(),
    });
    if judged.len() >= 2 {
        let (rc, rq, rf) = (
            evaluate_ranking(&cons, &quality),
            evaluate_ranking(&qanet, &quality),
            evaluate_ranking(&fused, &quality),
        );
        let baselines = depthmine_qanet::evaluate_baselines(&subset, &quality);
        v["spearman_consistency_gt"] = serde_json::json!(spearman(&cons, &quality));
        v["spearman_qanet_gt"] = serde_json::json!(spearman(&qanet, &quality));
        v["spearman_consistency_qanet"] = serde_json::json!(spearman(&cons, &qanet));
        v["auc_upper"] = serde_json::json!(rq.auc_upper);
        v["auc_random"] = serde_json::json!(rq.auc_random);
        let mut rankings = serde_json::Map::new();
        for (name, r) in [("consistency", &rc), ("qanet", &rq), ("qanet+consistency", &rf)] {
            rankings.insert(name.into(), serde_json::json!({"auc": r.auc, "gap_share": r.gap_share}));
        }
        for (b, r) in &baselines {
            rankings.insert(
                b.name().into(),
                serde_json::json!({"auc": r.auc, "gap_share": r.gap_share}),
            );
        }
        v["rankings"] = serde_json::Value::Object(rankings);
    }
    if args.json {
        print_line(&serde_json::to_string(&v)?)?;
        return Ok(ExitStatus::Success);
    }
    let mut out = format!(
        "{} reconstructions, {} with a partner sharing a frame; mean cross-reconstruction agreement {:.3}\n",
        records.len(),
        with.len(),
        mean_agreement
    );
    if let Some(rankings) = v["rankings"].as_object() {
        out.push_str(&format!(
            "on the {} with GT quality: Spearman with GT — consistency {:.3}, QANet {:.3}; consistency vs QANet {:.3}\n\
             AUC upper bound {:.2} %, random {:.2} %\n\n| ranking | AUC % | gap share |\n|---|---|---|\n",
            judged.len(),
            v["spearman_consistency_gt"].as_f64().unwrap_or(f64::NAN),
            v["spearman_qanet_gt"].as_f64().unwrap_or(f64::NAN),
            v["spearman_consistency_qanet"].as_f64().unwrap_or(f64::NAN),
            v["auc_upper"].as_f64().unwrap_or(f64::NAN),
            v["auc_random"].as_f64().unwrap_or(f64::NAN),
        ));
        let names = ["consistency", "qanet", "qanet+consistency"]
            .into_iter()
            .chain(Baseline::ALL.iter().map(|b| b.name()));
        for name in names {
            let r = &rankings[name];
            out.push_str(&format!(
                "| {name} | {:.2} | {:.3} |\n",
                r["auc"].as_f64().unwrap_or(f64::NAN),
                r["gap_share"].as_f64().unwrap_or(f64::NAN)
            ));
        }
    } else {
        out.push_str("(no GT quality on reconstructions with a partner: nothing to correlate)\n");
    }
    print_line(out.trim_end())?;
    Ok(ExitStatus::Success)
}
