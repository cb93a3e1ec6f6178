//! `depthmine qanet calibrate`: QANet score → expected GT quality by isotonic regression on
//! one labelled set, judged on another: how far its predictions are from the test set's GT
//! quality (against predicting the training mean), and the τ a target quality gives, with its
//! precision and yield on the test set beside the default τ's and the relative rule's (the
//! top fraction of each sequence, as `mine --keep-top-fraction` keeps per video).

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;
use depthmine_qanet::{default_device, IsotonicCalibration};

use crate::commands::qanet::eval::{load_model, read_set_with_quality};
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

/// (mean quality of the records `keep` takes, their share), NaN quality when it takes none.
fn precision_yield(quality: &[f64], keep: impl Fn(usize) -> bool) -> (f64, f64) {
    let kept: Vec<f64> = (0..quality.len()).filter(|&i| keep(i)).map(|i| quality[i]).collect();
    let precision = if kept.is_empty() {
        f64::NAN
    } else {
        kept.iter().sum::<f64>() / kept.len() as f64
    };
    (precision, kept.len() as f64 / quality.len().max(1) as f64)
}

/// (precision, yield) of the records scoring ≥ τ.
fn tau_precision_yield(score: &[f64], quality: &[f64], tau: f64) -> (f64, f64) {
    precision_yield(quality, |i| score[i] >= tau)
}

/// (precision, yield) of keeping the top `fraction` of each sequence's reconstructions (ties
/// included), ranked as `mine --keep-top-fraction --rank-by` ranks them (`agreement`: each
/// record's cross-reconstruction agreement, for the fused rank).
fn top_fraction_precision_yield(
    records: &[depthmine_dataset::ReconstructionRecord],
    score: &[f64],
    agreement: &[Option<f64>],
    quality: &[f64],
    fraction: f64,
    by: depthmine_mine::RankBy,
) -> (f64, f64) {
    let mut names: Vec<&str> = records.iter().map(|r| r.sequence.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    let groups: Vec<usize> = records
        .iter()
        .map(|r| names.binary_search(&r.sequence.as_str()).unwrap_or(0))
        .collect();
    let rule = depthmine_mine::TopFraction {
        fraction,
        scope: depthmine_mine::RankScope::Video,
        by,
    };
    let keys = rule.keys(score, agreement, &groups);
    let cutoffs = rule.cutoffs(&keys, &groups);
    precision_yield(quality, |i| keys[i] >= cutoffs[groups[i]])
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
    let (p_default, y_default) = tau_precision_yield(&test_s, &test_q, default_tau);
    let calibrated = tau.map(|t| tau_precision_yield(&test_s, &test_q, t));
    // The agreement among the test records themselves (a sequence's reconstructions share frames).
    let agreement: Vec<Option<f64>> =
        depthmine_qanet::cross_reconstruction_consistency(&test, &depthmine_qanet::ConsistencyOptions::default())
            .into_iter()
            .map(|c| c.map(|c| c.agreement))
            .collect();
    let top = |by| top_fraction_precision_yield(&test, &test_s, &agreement, &test_q, args.top_fraction, by);
    let (p_top, y_top) = top(depthmine_mine::RankBy::Score);
    let (p_fused, y_fused) = top(depthmine_mine::RankBy::ScoreAndAgreement);
    if let Some(out) = &args.out {
        depthmine_dataset::write_atomically(out, serde_json::to_string_pretty(&calibration)?.as_bytes())?;
    }
    let v = serde_json::json!({
        "train": train.len(), "test": test.len(),
        "mae_calibrated": mae_calibrated, "mae_constant": mae_constant,
        "target_quality": args.target_quality, "tau": tau,
        "test_precision": calibrated.map(|c| c.0), "test_yield": calibrated.map(|c| c.1),
        "default_tau": default_tau, "default_test_precision": p_default, "default_test_yield": y_default,
        "top_fraction": args.top_fraction, "top_fraction_test_precision": p_top, "top_fraction_test_yield": y_top,
        "top_fraction_fused_test_precision": p_fused, "top_fraction_fused_test_yield": y_fused,
        "test_mean_quality": test_q.iter().sum::<f64>() / test_q.len() as f64,
    });
    if args.json {
        print_line(&serde_json::to_string(&v)?)?;
        return Ok(ExitStatus::Success);
    }
    let tau_text = match (tau, calibrated) {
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
    Ok(ExitStatus::Success)
}
