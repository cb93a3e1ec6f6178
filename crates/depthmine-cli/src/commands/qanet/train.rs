//! `depthmine qanet train`: train QANet on a set from `build-set`, split by sequence.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::{Args, ValueEnum};
use depthmine_geometry::ReconstructionRecord;
use depthmine_qanet::{default_device, train, Ablation, RecordCues, TrainOptions, MAX_POINTS};
use indicatif::{ProgressBar, ProgressStyle};

use crate::commands::qanet::baselines::read_set;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum AblateArg {
    #[value(name = "2d")]
    TwoD,
    Sampson,
    Angle,
    Focal,
    Reproj,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    #[arg(long)]
    pub train: PathBuf,
    /// Validation set; without it, every tenth sequence (by name) of the training set is held out.
    #[arg(long)]
    pub val: Option<PathBuf>,
    /// Model file to write (JSON, atomically).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 8)]
    pub epochs: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Train without these cues (paper Table 3).
    #[arg(long, value_enum)]
    pub ablate: Vec<AblateArg>,
    #[arg(long)]
    pub no_progress: bool,
}

pub fn to_examples(records: &[ReconstructionRecord]) -> Vec<(RecordCues, f32)> {
    records
        .iter()
        .filter_map(|r| {
            r.gt_quality
                .map(|q| (RecordCues::from_record(r, MAX_POINTS), q.mean as f32))
        })
        .collect()
}

pub fn run(args: &TrainArgs) -> Result<ExitStatus> {
    let records = read_set(&args.train).map_err(CliError::bad_input)?;
    let (train_records, val_records): (Vec<ReconstructionRecord>, Vec<ReconstructionRecord>) = match &args.val {
        Some(v) => (records, read_set(v).map_err(CliError::bad_input)?),
        None => {
            // Split by sequence, never by pair: no scene is in both.
            let names: BTreeSet<&str> = records.iter().map(|r| r.sequence.as_str()).collect();
            let held: BTreeSet<String> = names
                .iter()
                .enumerate()
                .filter(|(i, _)| i % 10 == 9)
                .map(|(_, n)| n.to_string())
                .collect();
            records.into_iter().partition(|r| !held.contains(&r.sequence))
        }
    };
    let (tr, va) = (to_examples(&train_records), to_examples(&val_records));
    if tr.is_empty() {
        return Err(
            CliError::bad_input(anyhow::anyhow!("{}: no records with gt_quality", args.train.display())).into(),
        );
    }
    let ablation = Ablation {
        no_2d: args.ablate.contains(&AblateArg::TwoD),
        no_sampson: args.ablate.contains(&AblateArg::Sampson),
        no_angle: args.ablate.contains(&AblateArg::Angle),
        no_focal: args.ablate.contains(&AblateArg::Focal),
        no_reproj: args.ablate.contains(&AblateArg::Reproj),
    };
    let options = TrainOptions {
        epochs: args.epochs,
        seed: args.seed,
        ablation,
        ..Default::default()
    };
    let bar = if args.no_progress {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(args.epochs as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] epoch {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t = Instant::now();
    let device = default_device(true);
    let trained = train(&tr, (!va.is_empty()).then_some(&va[..]), &options, &device, |e| {
        bar.set_message(format!(
            "loss {:.4} val AUC {}",
            e.mean_loss,
            e.val_auc.map_or("-".into(), |a| format!("{a:.2}"))
        ));
        bar.inc(1);
    });
    bar.finish_and_clear();
    let training = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "train": args.train.display().to_string(),
        "train_records": tr.len(),
        "validation_records": va.len(),
        "options": options,
        "history": trained.history,
        "seconds": t.elapsed().as_secs_f64(),
        "depthmine": env!("CARGO_PKG_VERSION"),
    });
    let json =
        depthmine_qanet::model_file::to_json(&trained.model, &trained.standardization, &trained.ablation, training);
    crate::atomic::write_atomically(&args.out, json.as_bytes())?;
    let best = trained
        .history
        .iter()
        .filter_map(|e| e.val_auc)
        .fold(f64::NAN, f64::max);
    print_line(&format!(
        "trained on {} reconstructions ({} validation) in {:.1} s; best validation AUC {best:.2} % -> {}",
        tr.len(),
        va.len(),
        t.elapsed().as_secs_f64(),
        args.out.display()
    ))?;
    Ok(ExitStatus::Success)
}
