//! `depthmine qanet calibrate`: QANet score → expected GT quality by isotonic regression on
//! one labelled set, judged on another: how far its predictions are from the test set's GT
//! quality (against predicting the training mean), and the τ a target quality gives, with its
//! precision and yield on the test set beside the default τ's and the relative rule's (the
//! top fraction of each sequence, as `mine --keep-top-fraction` keeps per video). Each rule is
//! also counted on the pairs the miner could write from what it keeps
//! (`gt_quality.ordered_pairs`, the mining GT test's measure), beside the oracle that ranks by
//! that figure itself.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;
use depthmine_qanet::{default_device, IsotonicCalibration};

use crate::commands::qanet::eval::{load_model, read_set_with_quality};
use crate::commands::qanet::train::sequence_indices;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Records with GT quality to fit the calibration on.
    #[arg(long)]
    pub train: PathBuf,
    /// Records with GT quality to judge it on (never the training set's sequences).
    #[arg(long)]
    pub test: PathBuf,
    /// Model file; the shipped model if omitted.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The expected quality τ must reach.
    #[arg(long, default_value_t = 0.9)]
    pub target_quality: f64,
    /// The relative rule judged beside τ: the top F of each test sequence's scores.
    #[arg(long, default_value_t = 0.3)]
    pub top_fraction: f64,
    /// Write the calibration (JSON) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// One JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// What a keep rule takes from a test set.
#[derive(Debug, Clone, Copy)]
struct Kept {
    /// Mean GT quality of the records kept (NaN when none).
    precision: f64,
    /// Mean GT agreement of the pairs the miner could write from them
    /// (`gt_quality.ordered_pairs`; NaN when none has it).
    ordered_pairs: f64,
    /// Share of the records kept.
    fraction: f64,
}

fn mean_or_nan(v: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// The records `keep` takes, of `quality` and `ordered` (each record's ordered-pair agreement).
fn kept(quality: &[f64], ordered: &[Option<f64>], keep: impl Fn(usize) -> bool) -> Kept {
    let idx: Vec<usize> = (0..quality.len()).filter(|&i| keep(i)).collect();
    Kept {
        precision: mean_or_nan(idx.iter().map(|&i| quality[i])),
        ordered_pairs: mean_or_nan(idx.iter().filter_map(|&i| ordered[i])),
        fraction: idx.len() as f64 / quality.len().max(1) as f64,
    }
}

/// Whether each record is in the top `fraction` of its sequence's reconstructions (ties
/// included), ranked as `mine --keep-top-fraction --rank-by` ranks them (`agreement`: each
/// record's cross-reconstruction agreement, for the fused rank).
fn top_fraction_mask(
    records: &[depthmine_dataset::ReconstructionRecord],
    score: &[f64],
    agreement: &[Option<f64>],
    fraction: f64,
    by: depthmine_mine::RankBy,
) -> Vec<bool> {
    let groups = sequence_indices(&records.iter().collect::<Vec<_>>());
    let rule = depthmine_mine::TopFraction {
        fraction,
        scope: depthmine_mine::RankScope::Video,
        by,
    };
    let keys = rule.keys(score, agreement, &groups);
    let cutoffs = rule.cutoffs(&keys, &groups);
    (0..records.len()).map(|i| keys[i] >= cutoffs[groups[i]]).collect()
}

pub fn run(args: &CalibrateArgs) -> Result<ExitStatus> {
    if !(args.top_fraction > 0.0 && args.top_fraction <= 1.0) {
        bail!(CliError::bad_input(anyhow::anyhow!(
            "--top-fraction {} must be in (0, 1]",
            args.top_fraction
        )));
    }
    let device = default_device(false);
    let model = load_model(args.model.as_ref(), &device)?;
    let (train, train_q) = read_set_with_quality(&args.train)?;
    let (test, test_q) = read_set_with_quality(&args.test)?;
    if train.is_empty() || test.is_empty() {
        bail!(CliError::bad_input(anyhow::anyhow!(
            "both sets need records with gt_quality"
        )));
    }
    let (train_s, test_s) = (model.score_records(&train), model.score_records(&test));
    let Some(calibration) = IsotonicCalibration::fit(&train_s, &train_q) else {
        bail!(CliError::bad_input(anyhow::anyhow!(
            "{}: non-finite scores or qualities",
            args.train.display()
        )));
    };
    let mae = |pred: &dyn Fn(f64) -> f64| {
        test_s
            .iter()
            .zip(&test_q)
            .map(|(s, q)| (pred(*s) - q).abs())
            .sum::<f64>()
            / test_q.len() as f64
    };
    let train_mean = train_q.iter().sum::<f64>() / train_q.len() as f64;
    let (mae_calibrated, mae_constant) = (mae(&|s| calibration.predict(s)), mae(&|_| train_mean));
    let tau = calibration.threshold_for(args.target_quality);
    let default_tau = depthmine_mine::MineOptions::DEFAULT_THRESHOLD;
    let ordered: Vec<Option<f64>> = test
        .iter()
        .map(|r| r.gt_quality.and_then(|q| q.ordered_pairs))
        .collect();
    let all = kept(&test_q, &ordered, |_| true);
    let at_tau = |t: f64| kept(&test_q, &ordered, |i| test_s[i] >= t);
    let default = at_tau(default_tau);
    let calibrated = tau.map(at_tau);
    // The agreement among the test records themselves (a sequence's reconstructions share frames).
    let agreement: Vec<Option<f64>> =
        depthmine_qanet::cross_reconstruction_consistency(&test, &depthmine_qanet::ConsistencyOptions::default())
            .into_iter()
            .map(|c| c.map(|c| c.agreement))
            .collect();
    let top = |score: &[f64], by| {
        let mask = top_fraction_mask(&test, score, &agreement, args.top_fraction, by);
        kept(&test_q, &ordered, |i| mask[i])
    };
    let by_score = top(&test_s, depthmine_mine::RankBy::Score);
    let fused = top(&test_s, depthmine_mine::RankBy::ScoreAndAgreement);
    // What any ranking could keep at that fraction: the records ranked by their own
    // ordered-pair agreement (records without it last).
    let oracle = top(
        &ordered
            .iter()
            .map(|o| o.unwrap_or(f64::NEG_INFINITY))
            .collect::<Vec<_>>(),
        depthmine_mine::RankBy::Score,
    );
    let (p_default, y_default) = (default.precision, default.fraction);
    let (p_top, y_top) = (by_score.precision, by_score.fraction);
    let (p_fused, y_fused) = (fused.precision, fused.fraction);
    if let Some(out) = &args.out {
        depthmine_dataset::write_atomically(out, serde_json::to_string_pretty(&calibration)?.as_bytes())?;
    }
    let v = serde_json::json!({
        "train": train.len(), "test": test.len(),
        "mae_calibrated": mae_calibrated, "mae_constant": mae_constant,
        "target_quality": args.target_quality, "tau": tau,
        "test_precision": calibrated.map(|c| c.precision), "test_yield": calibrated.map(|c| c.fraction),
        "default_tau": default_tau, "default_test_precision": p_default, "default_test_yield": y_default,
        "top_fraction": args.top_fraction, "top_fraction_test_precision": p_top, "top_fraction_test_yield": y_top,
        "top_fraction_fused_test_precision": p_fused, "top_fraction_fused_test_yield": y_fused,
        "test_mean_quality": test_q.iter().sum::<f64>() / test_q.len() as f64,
        // The same rules counted on the pairs the miner could write (gt_quality.ordered_pairs).
        "ordered_pairs": {
            "test_mean": all.ordered_pairs,
            "default_tau": default.ordered_pairs,
            "calibrated_tau": calibrated.map(|c| c.ordered_pairs),
            "top_fraction": by_score.ordered_pairs,
            "top_fraction_fused": fused.ordered_pairs,
            "oracle_top_fraction": oracle.ordered_pairs,
        },
    });
    if args.json {
        print_line(&serde_json::to_string(&v)?)?;
        return Ok(ExitStatus::Success);
    }
    let tau_text = match (tau, calibrated.map(|c| (c.precision, c.fraction))) {
        (Some(t), Some((p, y))) => format!(
            "τ = {t:.3} (expected quality ≥ {} on train): test precision {p:.3}, yield {:.0} %",
            args.target_quality,
            100.0 * y
        ),
        _ => format!(
            "no score reaches an expected quality of {} on train",
            args.target_quality
        ),
    };
    print_line(&format!(
        "calibrated on {} records, judged on {}: mean |expected − GT quality| {mae_calibrated:.3} (predicting the \
         training mean: {mae_constant:.3})\n{tau_text}\ndefault τ = {default_tau}: test precision {p_default:.3}, \
         yield {:.0} %\ntop {:.0} % of each test sequence: precision {p_top:.3}, yield {:.0} %; ranked by score and \
         agreement (--rank-by fused): precision {p_fused:.3}, yield {:.0} % (test mean quality {:.3}: what a random \
         choice keeps)",
        train.len(),
        test.len(),
        100.0 * y_default,
        100.0 * args.top_fraction,
        100.0 * y_top,
        100.0 * y_fused,
        v["test_mean_quality"].as_f64().unwrap_or(f64::NAN)
    ))?;
    let f = |x: f64| if x.is_finite() { format!("{x:.3}") } else { "—".into() };
    print_line(&format!(
        "GT agreement of the pairs the miner could write (ordered pairs): all {}, default τ {}, top {:.0} % {}, \
         fused {}; an oracle's top {:.0} % {}",
        f(all.ordered_pairs),
        f(default.ordered_pairs),
        100.0 * args.top_fraction,
        f(by_score.ordered_pairs),
        f(fused.ordered_pairs),
        100.0 * args.top_fraction,
        f(oracle.ordered_pairs)
    ))?;
    Ok(ExitStatus::Success)
}
