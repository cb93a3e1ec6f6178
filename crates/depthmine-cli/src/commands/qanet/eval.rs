//! `depthmine qanet eval`: a model's quality-ranking AUC beside the upper bound, random and
//! the hand-made rankings.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_dataset::ReconstructionRecord;
use depthmine_qanet::{bootstrap_gap_shares, default_device, evaluate_ranking, Baseline, BootstrapOptions};

use crate::commands::qanet::baselines::read_set;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Model file; the shipped model if omitted.
    #[arg(long)]
    pub model: Option<PathBuf>,
    #[arg(long)]
    pub data: PathBuf,
    /// One JSON object: auc, auc_upper, auc_random, gap_share, top10, top20, baselines.
    #[arg(long)]
    pub json: bool,
    /// Write the curves (SVG) and the table (Markdown and JSON) into this folder.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Also resample the set's reconstructions this many times (with replacement) and give the
    /// 95 % interval of each ranking's gap share, and how often QANet's beats every hand-made
    /// one: on small sets the point figure alone says little. 0 = off.
    #[arg(long, default_value_t = 0)]
    pub bootstrap: usize,
    /// Seed of the resampling.
    #[arg(long, default_value_t = 0)]
    pub bootstrap_seed: u64,
}

/// The model of `--model`, or the shipped one.
pub fn load_model(path: Option<&PathBuf>, device: &depthmine_qanet::Device) -> Result<depthmine_qanet::LoadedModel> {
    Ok(match path {
        Some(p) => depthmine_qanet::model_file::load(p, device).map_err(|e| CliError::bad_input(e.into()))?,
        None => depthmine_qanet::shipped_model(device)?,
    })
}

/// The records of a set that have a GT quality, and those qualities.
pub fn read_set_with_quality(path: &std::path::Path) -> Result<(Vec<ReconstructionRecord>, Vec<f64>)> {
    let records: Vec<ReconstructionRecord> = read_set(path)
        .map_err(CliError::bad_input)?
        .into_iter()
        .filter(|r| r.gt_quality.is_some())
        .collect();
    let quality = records.iter().filter_map(|r| r.gt_quality.map(|q| q.mean)).collect();
    Ok((records, quality))
}

pub fn run(args: &EvalArgs) -> Result<ExitStatus> {
    let device = default_device(false);
    let model = load_model(args.model.as_ref(), &device)?;
    let (records, quality) = read_set_with_quality(&args.data)?;
    let scores = model.score_records(&records);
    let r = evaluate_ranking(&scores, &quality);
    let baseline_reports = depthmine_qanet::evaluate_baselines(&records, &quality);
    let baselines: Vec<(Baseline, f64)> = baseline_reports.iter().map(|(b, r)| (*b, r.auc)).collect();
    let mut table = serde_json::json!({
        "records": records.len(), "auc": r.auc, "auc_upper": r.auc_upper, "auc_random": r.auc_random,
        "gap_share": r.gap_share, "top10": r.top10, "top20": r.top20,
        "baselines": baselines.iter().map(|(b, a)| (b.name().to_string(), serde_json::json!(a))).collect::<serde_json::Map<_, _>>(),
    });
    let bootstrap = (args.bootstrap > 0)
        .then(|| {
            let mut rankings = vec![scores.clone()];
            rankings.extend(
                Baseline::ALL
                    .iter()
                    .map(|&b| depthmine_qanet::baseline_scores(&records, b)),
            );
            let options = BootstrapOptions {
                resamples: args.bootstrap,
                seed: args.bootstrap_seed,
                ..Default::default()
            };
            bootstrap_gap_shares(&rankings, &quality, &options)
        })
        .flatten();
    if let Some(b) = &bootstrap {
        table["bootstrap"] = serde_json::json!({
            "resamples": args.bootstrap, "level": 0.95, "qanet": b[0],
            "baselines": Baseline::ALL.iter().zip(&b[1..]).map(|(n, i)| (n.name().to_string(), serde_json::json!(i))).collect::<serde_json::Map<_, _>>(),
        });
    }
    if let Some(dir) = &args.report {
        write_report(dir, &r, &baseline_reports, &table)?;
    }
    if args.json {
        print_line(&serde_json::to_string(&table)?)?;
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
        if let Some(b) = &bootstrap {
            out.push_str(&format!(
                "gap share over {} resamples of the reconstructions: QANet {:.3} (95 % {:.3} – {:.3}), above every hand-made ranking in {:.0} % of them\n",
                args.bootstrap,
                b[0].median,
                b[0].low,
                b[0].high,
                100.0 * b[0].best_share
            ));
            for (n, i) in Baseline::ALL.iter().zip(&b[1..]) {
                out.push_str(&format!(
                    "  {:<28} {:.3} (95 % {:.3} – {:.3})\n",
                    n.name(),
                    i.median,
                    i.low,
                    i.high
                ));
            }
        } else if args.bootstrap > 0 {
            out.push_str("no resample has a quality gap: no bootstrap interval\n");
        }
        print_line(out.trim_end())?;
    }
    Ok(ExitStatus::Success)
}

/// curves.svg, curves.png, table.md and table.json in `dir`.
fn write_report(
    dir: &std::path::Path,
    qanet: &depthmine_qanet::RankingReport,
    baselines: &[(Baseline, depthmine_qanet::RankingReport)],
    table: &serde_json::Value,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
    let curve = |name: String, values: &[f64], rgb: (u8, u8, u8), bold: bool| depthmine_plot::Series {
        name,
        points: values
            .iter()
            .enumerate()
            .map(|(i, &v)| ((i + 1) as f64, 100.0 * v))
            .collect(),
        rgb,
        bold,
    };
    let random = vec![qanet.auc_random / 100.0; 100];
    let mut series = vec![
        curve(format!("QANet ({:.2})", qanet.auc), &qanet.curve, (214, 39, 40), true),
        curve(
            format!("Upperbound ({:.2})", qanet.auc_upper),
            &qanet.curve_upper,
            (0, 0, 0),
            false,
        ),
        curve(
            format!("Random ({:.2})", qanet.auc_random),
            &random,
            (127, 127, 127),
            false,
        ),
    ];
    let colours = [(31, 119, 180), (44, 160, 44), (148, 103, 189), (255, 127, 14)];
    for ((b, r), c) in baselines.iter().zip(colours) {
        series.push(curve(format!("{} ({:.2})", b.name(), r.auc), &r.curve, c, false));
    }
    let chart = depthmine_plot::line_chart(
        "Quality-ranking curves",
        "top n % of reconstructions by score",
        "mean GT quality (%)",
        &series,
    )?;
    depthmine_dataset::write_atomically(&dir.join("curves.svg"), chart.svg.as_bytes())?;
    depthmine_dataset::write_atomically(&dir.join("curves.png"), &chart.png)?;
    let mut md = format!(
        "| ranking | AUC % |\n|---|---|\n| QANet | {:.2} |\n| Upperbound | {:.2} |\n| Random | {:.2} |\n",
        qanet.auc, qanet.auc_upper, qanet.auc_random
    );
    for (b, r) in baselines {
        md.push_str(&format!("| {} | {:.2} |\n", b.name(), r.auc));
    }
    md.push_str(&format!(
        "\nQANet: {:.3} of the random→upper gap; mean GT quality of the top 10 % {:.3}, top 20 % {:.3}.\n",
        qanet.gap_share, qanet.top10, qanet.top20
    ));
    depthmine_dataset::write_atomically(&dir.join("table.md"), md.as_bytes())?;
    depthmine_dataset::write_atomically(&dir.join("table.json"), serde_json::to_string_pretty(table)?.as_bytes())?;
    Ok(())
}
