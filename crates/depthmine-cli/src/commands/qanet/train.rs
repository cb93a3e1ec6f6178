//! `depthmine qanet train`: train QANet on a set from `build-set`, split by sequence.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::{Args, ValueEnum};
use depthmine_dataset::ReconstructionRecord;
use depthmine_qanet::{
    cross_reconstruction_consistency, default_device, train_grouped, Ablation, ConsistencyOptions, PseudoExample,
    RecordCues, TrainOptions, MAX_POINTS,
};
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
    /// Also give the network each point's reconstructed depth in both views, relative to the
    /// record's median (beyond the paper, which gives positions only; the model file records it).
    #[arg(long)]
    pub depth_cue: bool,
    /// Records without GT (e.g. `mine --save-records` on unlabelled real video) trained on
    /// pseudo-labels: each record's cross-reconstruction consistency (`qanet consistency`),
    /// ranked only against the other records of its video.
    #[arg(long, num_args = 1..)]
    pub pseudo: Vec<PathBuf>,
    /// Weight of a pseudo-labelled batch's loss against a GT batch's.
    #[arg(long, default_value_t = 1.0)]
    pub pseudo_weight: f64,
    /// A record is pseudo-labelled only when at least this many keypoint pairs were compared
    /// with its partners (fewer give a noisy agreement).
    #[arg(long, default_value_t = 100)]
    pub pseudo_min_compared: usize,
    /// Rank each training reconstruction only against others of its own sequence (a batch
    /// holds one sequence), never one scene's level against another's.
    #[arg(long)]
    pub pairs_within_sequence: bool,
    #[arg(long)]
    pub no_progress: bool,
}

/// The pseudo-labelled examples of `paths`: every record with at least `min_compared`
/// keypoint pairs compared with the other records of its frames, labelled by its agreement,
/// grouped by sequence.
pub fn pseudo_examples(paths: &[PathBuf], min_compared: usize) -> Result<Vec<PseudoExample>> {
    let mut records = Vec::new();
    for path in paths {
        records.extend(read_set(path).map_err(CliError::bad_input)?);
    }
    let consistency = cross_reconstruction_consistency(&records, &ConsistencyOptions::default());
    let mut groups: BTreeMap<&str, usize> = BTreeMap::new();
    let mut out = Vec::new();
    for (r, c) in records.iter().zip(consistency) {
        let Some(c) = c.filter(|c| c.compared_pairs >= min_compared) else {
            continue;
        };
        let next = groups.len();
        let group = *groups.entry(r.sequence.as_str()).or_insert(next);
        out.push(PseudoExample {
            cues: RecordCues::from_record(r, MAX_POINTS),
            label: c.agreement as f32,
            group,
        });
    }
    if out.is_empty() && !paths.is_empty() {
        let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
        return Err(CliError::bad_input(anyhow::anyhow!(
            "{}: no record shares a frame with another ({min_compared}+ keypoint pairs compared), so none can be pseudo-labelled",
            names.join(", ")
        ))
        .into());
    }
    Ok(out)
}

/// The records with GT quality: those training and validation learn from.
fn labelled(records: &[ReconstructionRecord]) -> impl Iterator<Item = &ReconstructionRecord> {
    records.iter().filter(|r| r.gt_quality.is_some())
}

pub fn to_examples(records: &[ReconstructionRecord]) -> Vec<(RecordCues, f32)> {
    labelled(records)
        .filter_map(|r| {
            r.gt_quality
                .map(|q| (RecordCues::from_record(r, MAX_POINTS), q.mean as f32))
        })
        .collect()
}

/// Cues with their GT quality.
pub type Examples = Vec<(RecordCues, f32)>;

/// Each record's sequence as an index into the sorted names of `records`' sequences.
pub fn sequence_indices(records: &[&ReconstructionRecord]) -> Vec<usize> {
    let names: Vec<&str> = records
        .iter()
        .map(|r| r.sequence.as_str())
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    records
        .iter()
        .map(|r| names.binary_search(&r.sequence.as_str()).unwrap_or(0))
        .collect()
}

/// (train, validation) examples: the validation set if given, else every tenth sequence (by
/// name) of the training set, split by sequence, never by pair, so no scene is in both.
pub fn split_examples(
    train_path: &std::path::Path,
    val_path: Option<&std::path::Path>,
) -> Result<(Examples, Examples)> {
    split_examples_grouped(train_path, val_path).map(|(tr, va, _)| (tr, va))
}

/// [`split_examples`] with each training example's sequence ([`sequence_indices`]).
pub fn split_examples_grouped(
    train_path: &std::path::Path,
    val_path: Option<&std::path::Path>,
) -> Result<(Examples, Examples, Vec<usize>)> {
    let records = read_set(train_path).map_err(CliError::bad_input)?;
    let (train_records, val_records): (Vec<ReconstructionRecord>, Vec<ReconstructionRecord>) = match val_path {
        Some(v) => (records, read_set(v).map_err(CliError::bad_input)?),
        None => {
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
            CliError::bad_input(anyhow::anyhow!("{}: no records with gt_quality", train_path.display())).into(),
        );
    }
    let groups = sequence_indices(&labelled(&train_records).collect::<Vec<_>>());
    Ok((tr, va, groups))
}

pub fn ablation_of(flags: &[AblateArg]) -> Ablation {
    Ablation {
        no_2d: flags.contains(&AblateArg::TwoD),
        no_sampson: flags.contains(&AblateArg::Sampson),
        no_angle: flags.contains(&AblateArg::Angle),
        no_focal: flags.contains(&AblateArg::Focal),
        no_reproj: flags.contains(&AblateArg::Reproj),
        ..Ablation::default()
    }
}

/// Trains with a progress bar (hidden when `progress` is false) and returns the model file's JSON.
pub fn train_to_json(
    tr: &[(RecordCues, f32)],
    tr_groups: &[usize],
    pseudo: &[PseudoExample],
    va: &[(RecordCues, f32)],
    options: &TrainOptions,
    train_path: &std::path::Path,
    progress: bool,
) -> Result<(String, depthmine_qanet::Trained, f64)> {
    let bar = if progress {
        ProgressBar::new(options.epochs as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] epoch {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t = Instant::now();
    let device = default_device(true);
    let trained = train_grouped(
        tr,
        tr_groups,
        pseudo,
        (!va.is_empty()).then_some(va),
        options,
        &device,
        |e| {
            bar.set_message(format!(
                "loss {:.4} val AUC {}",
                e.mean_loss,
                e.val_auc.map_or("-".into(), |a| format!("{a:.2}"))
            ));
            bar.inc(1);
        },
    )?;
    bar.finish_and_clear();
    let seconds = t.elapsed().as_secs_f64();
    let training = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "train": train_path.display().to_string(),
        "train_records": tr.len(),
        "pseudo_records": pseudo.len(),
        "validation_records": va.len(),
        "options": options,
        "history": trained.history,
        "seconds": seconds,
        "depthmine": env!("CARGO_PKG_VERSION"),
    });
    let json =
        depthmine_qanet::model_file::to_json(&trained.model, &trained.standardization, &trained.ablation, training)?;
    Ok((json, trained, seconds))
}

pub fn run(args: &TrainArgs) -> Result<ExitStatus> {
    let (tr, va, groups) = split_examples_grouped(&args.train, args.val.as_deref())?;
    if !(args.pseudo_weight.is_finite() && args.pseudo_weight >= 0.0) {
        return Err(CliError::bad_input(anyhow::anyhow!("--pseudo-weight {} is not ≥ 0", args.pseudo_weight)).into());
    }
    let pseudo = pseudo_examples(&args.pseudo, args.pseudo_min_compared)?;
    let options = TrainOptions {
        epochs: args.epochs,
        seed: args.seed,
        ablation: Ablation {
            no_depth: !args.depth_cue,
            ..ablation_of(&args.ablate)
        },
        pseudo_weight: args.pseudo_weight,
        pairs_within_group: args.pairs_within_sequence,
        ..Default::default()
    };
    let (json, trained, seconds) = train_to_json(&tr, &groups, &pseudo, &va, &options, &args.train, !args.no_progress)?;
    depthmine_dataset::write_atomically(&args.out, json.as_bytes())?;
    let best = trained
        .history
        .iter()
        .filter_map(|e| e.val_auc)
        .fold(f64::NAN, f64::max);
    let with_pseudo = match pseudo.len() {
        0 => String::new(),
        n => format!(" and {n} pseudo-labelled"),
    };
    print_line(&format!(
        "trained on {} reconstructions{with_pseudo} ({} validation) in {:.1} s; best validation AUC {best:.2} % -> {}",
        tr.len(),
        va.len(),
        seconds,
        args.out.display()
    ))?;
    Ok(ExitStatus::Success)
}
