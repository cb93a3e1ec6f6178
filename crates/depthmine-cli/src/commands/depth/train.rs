//! `depthmine depth train`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use depthmine_depth::{
    device_named, load_model, save_model_noting, train, DepthModel, DepthTrainOptions, HourglassConfig, InputSize,
    Sample,
};
use indicatif::{ProgressBar, ProgressStyle};

use crate::commands::depth::read_samples;
use crate::commands::synth::parse_size;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct DepthTrainArgs {
    /// YouTube3D-format index files (several are joined).
    #[arg(long, required = true, num_args = 1..)]
    pub train: Vec<PathBuf>,
    /// Validation set (index or DIW CSV); without it, the images of every tenth video are held out.
    #[arg(long)]
    pub val: Option<PathBuf>,
    /// Model file to write (the best epoch; the latest epoch goes to MODEL.last).
    #[arg(long)]
    pub out: PathBuf,
    /// Training size HxW (multiples of 2^depth).
    #[arg(long, default_value = "96x128")]
    pub size: String,
    /// Channels of the top level.
    #[arg(long, default_value_t = 16)]
    pub width: usize,
    /// Levels of nesting.
    #[arg(long, default_value_t = 4)]
    pub depth: usize,
    /// Leave out the row-coordinate input channel (the network of Chen et al. 2016 as published).
    #[arg(long)]
    pub no_row_channel: bool,
    /// Start the output as the rule "the lower point is closer" (a learned gain on the row,
    /// the head at zero), so that training moves away from the rule only where the mined pairs
    /// disagree with it.
    #[arg(long)]
    pub row_prior: bool,
    #[arg(long, default_value_t = 10, conflicts_with = "minutes")]
    pub epochs: usize,
    /// Train for this long instead of a number of epochs.
    #[arg(long)]
    pub minutes: Option<f64>,
    #[arg(long, default_value_t = 8)]
    pub batch_size: usize,
    #[arg(long, default_value_t = 1e-3)]
    pub learning_rate: f64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// cpu (default), cuda, tch, tch-cuda (the GPU ones need the matching cargo feature).
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Continue from the weights in MODEL.last (or OUT) instead of a fresh network.
    #[arg(long)]
    pub resume: bool,
    /// Start from the weights of this model file instead of a fresh network (fine-tuning, e.g.
    /// of a network trained on mined renders first); its network and size must be the ones asked
    /// for. The optimiser starts afresh.
    #[arg(long, value_name = "MODEL", conflicts_with = "resume")]
    pub init: Option<PathBuf>,
    #[arg(long)]
    pub no_progress: bool,
}

/// (train, validation): the images of every tenth video (by folder name) are held out.
fn split_by_video(samples: Vec<Sample>) -> (Vec<Sample>, Vec<Sample>) {
    let video = |s: &Sample| s.image.parent().map(|p| p.display().to_string()).unwrap_or_default();
    let videos: BTreeSet<String> = samples.iter().map(video).collect();
    let held: BTreeSet<&String> = videos
        .iter()
        .enumerate()
        .filter(|(i, _)| i % 10 == 9)
        .map(|(_, v)| v)
        .collect();
    samples.into_iter().partition(|s| !held.contains(&video(s)))
}

pub fn run(args: &DepthTrainArgs) -> Result<ExitStatus> {
    let (w, h) = parse_size(&args.size).map_err(CliError::bad_input)?;
    let mut all = Vec::new();
    for t in &args.train {
        all.extend(read_samples(t)?);
    }
    let (train_set, val) = match &args.val {
        Some(v) => (all, read_samples(v)?),
        None => split_by_video(all),
    };
    let options = DepthTrainOptions {
        size: InputSize {
            width: w as usize,
            height: h as usize,
        },
        network: HourglassConfig {
            width: args.width,
            depth: args.depth,
            row_channel: !args.no_row_channel,
            row_prior: args.row_prior,
        },
        epochs: if args.minutes.is_some() {
            usize::MAX
        } else {
            args.epochs
        },
        time_budget_s: args.minutes.map(|m| m * 60.0),
        batch_size: args.batch_size,
        learning_rate: args.learning_rate,
        seed: args.seed,
        ..Default::default()
    };
    options.validate().map_err(|e| CliError::bad_input(e.into()))?;
    let device = device_named(&args.device, true).map_err(|e| CliError::bad_input(e.into()))?;
    // The weights to start from, refused when their network or size is not the one asked for.
    let start_model = |from: &Path| -> Result<DepthModel> {
        let m = load_model(from, &device).map_err(|e| CliError::bad_input(e.into()))?;
        if m.config != options.network || m.size != options.size {
            return Err(CliError::bad_input(anyhow::anyhow!(
                "{}: the model is {:?} at {}, not the requested {:?} at {}",
                from.display(),
                m.config,
                m.size,
                options.network,
                options.size
            ))
            .into());
        }
        Ok(m)
    };
    let last = args.out.with_extension("last");
    let start = if args.resume {
        Some(start_model(if last.is_file() { &last } else { &args.out })?)
    } else {
        args.init.as_deref().map(start_model).transpose()?
    };
    // Provenance: the weights a fine-tuning started from, in every file it writes (the
    // checkpoints too) and kept when it is resumed.
    let init_source: Option<serde_json::Value> = match (&args.init, &start) {
        (Some(from), _) => Some(serde_json::json!(from.display().to_string())),
        // Without --init a start model is a resumed one.
        (None, Some(resumed)) => resumed.training.get("init").cloned(),
        _ => None,
    };
    let notes: Vec<(&str, serde_json::Value)> = init_source.into_iter().map(|v| ("init", v)).collect();
    let bar = if args.no_progress {
        ProgressBar::hidden()
    } else {
        ProgressBar::new_spinner()
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} {msg}").unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    let last_whdr = std::cell::RefCell::new(String::from("-"));
    let mut checkpoint_error = None;
    let trained = train(
        &train_set,
        &val,
        &options,
        start,
        &device,
        |step, loss| {
            bar.set_message(format!("step {step} loss {loss:.4} val WHDR {}", last_whdr.borrow()));
            bar.tick();
        },
        |epoch, model| {
            if let Some(w) = epoch.val_whdr {
                *last_whdr.borrow_mut() = format!("{w:.2} %");
                tracing::info!(
                    "epoch {}: loss {:.4}, validation WHDR {w:.2} %",
                    epoch.epoch,
                    epoch.mean_loss
                );
            }
            if let Err(e) = save_model_noting(model, &notes, &last) {
                checkpoint_error.get_or_insert(e);
            }
        },
    )
    .map_err(|e| match e {
        depthmine_depth::DepthError::Io { .. } => anyhow::Error::from(e),
        other => CliError::bad_input(other.into()).into(),
    })?;
    bar.finish_and_clear();
    if let Some(e) = checkpoint_error {
        return Err(e.into());
    }
    save_model_noting(&trained.model, &notes, &args.out)?;
    let best = trained
        .history
        .iter()
        .filter_map(|e| e.val_whdr)
        .reduce(f64::min)
        .map_or("none (no validation set)".to_string(), |w| format!("{w:.2} %"));
    let steps: usize = trained.history.iter().map(|e| e.steps).sum();
    print_line(&format!(
        "trained on {} images ({} validation), {} epochs, {steps} steps in {:.0} s; best validation WHDR {best} -> {}",
        train_set.len(),
        val.len(),
        trained.history.len(),
        trained.history.last().map_or(0.0, |e| e.seconds),
        args.out.display()
    ))?;
    Ok(ExitStatus::Success)
}
