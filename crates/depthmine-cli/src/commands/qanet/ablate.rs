//! `depthmine qanet ablate`: retrains QANet without each cue and prints the paper's Table 3
//! layout (AUC per variant and test set, then Upperbound and Random).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use depthmine_qanet::{default_device, evaluate_ranking, model_file, TrainOptions};

use crate::commands::qanet::eval::read_set_with_quality;
use crate::commands::qanet::train::{ablation_of, split_examples, train_to_json, AblateArg};
use crate::exit::ExitStatus;
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct AblateArgs {
    #[arg(long)]
    pub train: PathBuf,
    /// Validation set; without it, every tenth sequence of the training set is held out.
    #[arg(long)]
    pub val: Option<PathBuf>,
    /// Test sets (one column each), e.g. a held-out synthetic set and a real one.
    #[arg(long, required = true, num_args = 1..)]
    pub test: Vec<PathBuf>,
    /// Folder for table.md, table.json and the six models.
    #[arg(long)]
    pub report: PathBuf,
    #[arg(long, default_value_t = 8)]
    pub epochs: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long)]
    pub no_progress: bool,
}

/// The paper's rows: (label, cues removed).
const VARIANTS: [(&str, &[AblateArg]); 6] = [
    ("-2D", &[AblateArg::TwoD]),
    ("-Sam", &[AblateArg::Sampson]),
    ("-Ang", &[AblateArg::Angle]),
    ("-Focal", &[AblateArg::Focal]),
    ("-RepErr", &[AblateArg::Reproj]),
    ("Full", &[]),
];

pub fn run(args: &AblateArgs) -> Result<ExitStatus> {
    let (tr, va) = split_examples(&args.train, args.val.as_deref())?;
    let tests: Vec<(String, Vec<_>, Vec<f64>)> = args
        .test
        .iter()
        .map(|p| {
            let (records, quality) = read_set_with_quality(p)?;
            Ok((p.display().to_string(), records, quality))
        })
        .collect::<Result<_>>()?;
    std::fs::create_dir_all(&args.report)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", args.report.display()))?;
    let device = default_device(false);
    let t = Instant::now();
    let mut rows = Vec::new();
    for (label, removed) in VARIANTS {
        let options = TrainOptions {
            epochs: args.epochs,
            seed: args.seed,
            ablation: ablation_of(removed),
            ..Default::default()
        };
        let (json, _, seconds) = train_to_json(&tr, &[], &[], &va, &options, &args.train, !args.no_progress)?;
        let name = format!("qanet{}.json", label.replace('-', "-no").to_lowercase());
        depthmine_dataset::write_atomically(&args.report.join(&name), json.as_bytes())?;
        let model = model_file::from_json(&json, &name, &device)?;
        let aucs: Vec<f64> = tests
            .iter()
            .map(|(_, records, quality)| evaluate_ranking(&model.score_records(records), quality).auc)
            .collect();
        tracing::info!("{label}: trained in {seconds:.0} s, AUC {aucs:?}");
        rows.push((label, aucs));
    }
    let bounds: Vec<(f64, f64)> = tests
        .iter()
        .map(|(_, _, q)| {
            let r = evaluate_ranking(q, q);
            (r.auc_upper, r.auc_random)
        })
        .collect();
    let mut md = format!(
        "| QANet variant | {} |\n|---|{}\n",
        tests.iter().map(|t| t.0.as_str()).collect::<Vec<_>>().join(" | "),
        "---|".repeat(tests.len())
    );
    let row = |label: &str, values: &mut dyn Iterator<Item = f64>| {
        let cells: Vec<String> = values.map(|a| format!("{a:.2} %")).collect();
        format!("| {label} | {} |\n", cells.join(" | "))
    };
    for (label, aucs) in &rows {
        let label = if *label == "Full" { "**Full**" } else { label };
        md.push_str(&row(label, &mut aucs.iter().copied()));
    }
    md.push_str(&row("Upperbound", &mut bounds.iter().map(|b| b.0)));
    md.push_str(&row("Random Ranking", &mut bounds.iter().map(|b| b.1)));
    md.push_str(&format!(
        "\nTrained on {} ({} reconstructions, {} validation), {} epochs, seed {}; {:.0} s in all.\n",
        args.train.display(),
        tr.len(),
        va.len(),
        args.epochs,
        args.seed,
        t.elapsed().as_secs_f64()
    ));
    let table = serde_json::json!({
        "test_sets": tests.iter().map(|t| serde_json::json!({"path": t.0, "records": t.1.len()})).collect::<Vec<_>>(),
        "variants": rows.iter().map(|(l, a)| serde_json::json!({"variant": l, "auc": a})).collect::<Vec<_>>(),
        "upperbound": bounds.iter().map(|b| b.0).collect::<Vec<_>>(),
        "random": bounds.iter().map(|b| b.1).collect::<Vec<_>>(),
        "epochs": args.epochs, "seed": args.seed, "train_records": tr.len(),
    });
    depthmine_dataset::write_atomically(&args.report.join("table.md"), md.as_bytes())?;
    depthmine_dataset::write_atomically(
        &args.report.join("table.json"),
        serde_json::to_string_pretty(&table)?.as_bytes(),
    )?;
    print_line(md.trim_end())?;
    Ok(ExitStatus::Success)
}
