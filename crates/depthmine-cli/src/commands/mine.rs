//! `depthmine mine`: inputs (paths, globs, list files) → the miner, with progress bars, shards
//! (flag or array-job environment), a summary, and exit code 3 when some inputs failed.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result};
use clap::Args;
use depthmine_dataset::{DatasetError, Layout};
use depthmine_mine::{
    select_shard, ExternalRecords, FrameChoice, MineError, MineEvent, MineOptions, MineSummary, Miner, PairOptions,
    PrescreenOptions, RankBy, RankScope, Reconstructor, Scorer, Shard, TopFraction,
};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::commands::features_args::FeatureArgs;
use crate::commands::qanet::eval::load_model;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct MineArgs {
    /// Videos (any container/codec FFmpeg reads), image folders, globs ("clips/*.mp4"), or
    /// @FILE: a list file with one input per line.
    #[arg(required_unless_present = "list")]
    pub inputs: Vec<String>,
    /// A list file with one input per line (as @FILE).
    #[arg(long)]
    pub list: Option<PathBuf>,
    /// Dataset folder (created; a run into an existing one resumes it).
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// This worker's share: I/N takes inputs I, I+N, I+2N, … (0-based).
    #[arg(long, conflicts_with = "shards")]
    pub shard: Option<String>,
    /// Number of shards, the index read from SLURM_ARRAY_TASK_ID (minus SLURM_ARRAY_TASK_MIN) or
    /// JOB_COMPLETION_INDEX. Without --shard or --shards every input is mined, inside an array job too.
    #[arg(long)]
    pub shards: Option<usize>,
    /// Continue a folder whose run.json is missing or was written by another depthmine version
    /// (its options and model must still match).
    #[arg(long)]
    pub force_resume: bool,
    /// Keep reconstructions whose QANet score is at least this [default: 5.61, the shipped
    /// model's τ; another model needs its own, from `qanet threshold`].
    #[arg(long, conflicts_with = "no_filter")]
    pub threshold: Option<f64>,
    /// Keep every reconstruction (the unfiltered YT_UF baseline): a frame takes the
    /// reconstruction with the most points, QANet plays no part (scores are still recorded).
    #[arg(long)]
    pub no_filter: bool,
    /// Refine focal and pose on the matches near F after the focal search (the default of
    /// `two-view` and `reconstruct`; off here: the shipped QANet learned the search's cues).
    #[arg(long)]
    pub pose_refinement: bool,
    /// A relative keep rule: keep a reconstruction only when its score is among the top F
    /// (0 < F ≤ 1, rounded up) of its video's or shot's (--rank-per) reconstructions. Without
    /// --threshold it replaces τ; with it, a reconstruction must pass both.
    #[arg(long, conflicts_with = "no_filter")]
    pub keep_top_fraction: Option<f64>,
    /// Where --keep-top-fraction ranks: per video or per shot.
    #[arg(long, value_enum, default_value = "video", requires = "keep_top_fraction")]
    pub rank_per: RankPer,
    /// What --keep-top-fraction ranks by: QANet's score, or its rank fused with each
    /// reconstruction's agreement with the other reconstructions of its frames (no GT).
    #[arg(long, value_enum, default_value = "score", requires = "keep_top_fraction")]
    pub rank_by: RankByArg,
    /// Use these reconstructions (JSON lines of depthmine records, e.g. from another SfM tool)
    /// instead of depthmine's own SIFT and two-view steps; a record's "sequence" is the input's
    /// path, file name or video id, its "frames" a planned pair. Unlisted pairs are rejected.
    #[arg(long)]
    pub reconstructions: Option<PathBuf>,
    /// QANet model file; the shipped model if omitted.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Also write each written image's reconstruction as a COLMAP text model in
    /// `DIR/reconstructions/<video_id>/<frame>/` (open it in COLMAP's GUI to debug a dataset).
    #[arg(long, conflicts_with = "reconstructions")]
    pub keep_reconstructions: bool,
    /// Also write every reconstruction, kept or not, as a QANet record (the `qanet build-set`
    /// format, no GT) in `DIR/qanet-records/<video_id>.jsonl`: score it with another model,
    /// pseudo-label it (`qanet train --pseudo`) or mine again without SIFT (`--reconstructions`).
    #[arg(long)]
    pub save_records: bool,
    /// Working size: the long side of the frames in pixels (never upscaled); 0 keeps the native size.
    #[arg(long, default_value_t = 640)]
    pub max_long_side: u32,
    /// Temporal gap range of the frame pairs, MIN:MAX frames.
    #[arg(long, default_value_t = default_gap())]
    pub gap: String,
    /// One pair per this many frames of a shot.
    #[arg(long, default_value_t = PairOptions::default().frames_per_pair)]
    pub frames_per_pair: usize,
    /// Pair frames on a grid of this stride, so pairs share frames (fewer SIFT runs); 1 = any frame.
    #[arg(long, default_value_t = PairOptions::default().frame_stride)]
    pub frame_stride: usize,
    /// Drop a planned pair before SIFT when 80 % of its tracked corners moved less than this
    /// many pixels at 320 columns (the camera barely moved: τ would reject it); 0 = off. Runs
    /// only when pairs are kept by τ alone (not with --no-filter or --keep-top-fraction).
    #[arg(long, default_value_t = PrescreenOptions::default().min_flow_px)]
    pub min_flow_px: f32,
    /// Frames decoded ahead on a thread of their own while the last segment's pairs are
    /// reconstructed (with more than one job thread; 0 decodes in line). Same output; bounds the
    /// extra memory (a 1296×720 clip, 100 frames: ~15 MiB more peak RSS than in line, ~15 %
    /// less wall time on 2 cores).
    #[arg(long, default_value_t = MineOptions::DEFAULT_DECODE_AHEAD_FRAMES)]
    pub decode_ahead: usize,
    /// At most this many pairs per shot (default: no cap; a shot gives one pair per
    /// --frames-per-pair frames however long it is).
    #[arg(long)]
    pub max_pairs_per_shot: Option<usize>,
    /// At most this many relative-depth pairs per image.
    #[arg(long, default_value_t = 300)]
    pub pairs_per_image: usize,
    /// Skip point pairs whose depth ratio is below this.
    #[arg(long, default_value_t = 1.02)]
    pub depth_ratio: f64,
    /// Let FFmpeg open any container and protocol, playlists (HLS, concat) included. Off by
    /// default: a playlist disguised as a video would make FFmpeg read other files.
    #[arg(long)]
    pub allow_any_demuxer: bool,
    /// No progress bars.
    #[arg(long)]
    pub no_progress: bool,
    #[command(flatten)]
    pub features: FeatureArgs,
}

/// `--rank-per`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RankPer {
    /// All reconstructions of a video.
    Video,
    /// The reconstructions of each shot.
    Shot,
}

/// `--rank-by`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RankByArg {
    /// QANet's score.
    Score,
    /// The mean of the score's and the agreement's normalised ranks in the group.
    Fused,
}

fn has_glob(s: &str) -> bool {
    s.contains(['*', '?', '['])
}

fn read_list(path: &Path) -> Result<Vec<String>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read the list file {}", path.display()))?;
    Ok(text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect())
}

/// Paths, globs (sorted matches) and list files, in the order given, without duplicates. A
/// path that does not exist is kept: it becomes a failure of the run, not an abort.
pub fn expand_inputs(inputs: &[String], list: Option<&Path>) -> Result<Vec<PathBuf>> {
    let mut words: Vec<String> = Vec::new();
    for i in inputs {
        match i.strip_prefix('@') {
            Some(file) => words.extend(read_list(Path::new(file))?),
            None => words.push(i.clone()),
        }
    }
    if let Some(l) = list {
        words.extend(read_list(l)?);
    }
    let mut out: Vec<PathBuf> = Vec::new();
    for w in words {
        if has_glob(&w) && !Path::new(&w).exists() {
            let mut matches: Vec<PathBuf> = glob::glob(&w)
                .with_context(|| format!("bad glob {w:?}"))?
                .filter_map(|p| p.ok())
                .collect();
            matches.sort();
            if matches.is_empty() {
                out.push(PathBuf::from(w));
            }
            out.extend(matches);
        } else {
            out.push(PathBuf::from(w));
        }
    }
    let mut seen = std::collections::HashSet::new();
    out.retain(|p| seen.insert(p.clone()));
    Ok(out)
}

fn env_usize(name: &str) -> Option<usize> {
    std::env::var(name).ok()?.trim().parse().ok()
}

/// The shard from `--shard`, or `--shards` with the index an array job provides.
pub fn shard_of(shard: Option<&str>, shards: Option<usize>) -> Result<Shard> {
    if let Some(s) = shard {
        return Shard::parse(s).map_err(|e| CliError::bad_input(anyhow::anyhow!(e)).into());
    }
    // Only when asked: an array job's environment alone never splits the inputs.
    let Some(count) = shards else {
        if let Some(n) = env_usize("SLURM_ARRAY_TASK_COUNT") {
            tracing::warn!(
                "SLURM_ARRAY_TASK_COUNT={n} but no --shards: every task of the array mines every input (add --shards {n} to split them)"
            );
        }
        return Ok(Shard::ALL);
    };
    let index = match (env_usize("SLURM_ARRAY_TASK_ID"), env_usize("JOB_COMPLETION_INDEX")) {
        (Some(id), _) => id - env_usize("SLURM_ARRAY_TASK_MIN").unwrap_or(0).min(id),
        (None, Some(i)) => i,
        (None, None) => {
            return Err(CliError::bad_input(anyhow::anyhow!(
                "--shards {count} needs SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX in the environment (or use --shard I/N)"
            ))
            .into())
        }
    };
    Shard::new(index, count).map_err(|e| CliError::bad_input(anyhow::anyhow!(e)).into())
}

/// `--gap`'s default, from the library's.
fn default_gap() -> String {
    let p = PairOptions::default();
    format!("{}:{}", p.gap_min, p.gap_max)
}

pub fn mine_options(args: &MineArgs) -> Result<MineOptions> {
    let mut o = MineOptions::new(args.features.backend()?);
    o.sift = args.features.sift_options();
    o.sift.first_octave = args
        .features
        .first_octave
        .unwrap_or(MineOptions::new(o.backend).sift.first_octave);
    o.matching = args.features.match_options();
    o.seed = args.seed;
    o.two_view.refinement.enabled = args.pose_refinement;
    if args.model.is_some() && args.threshold.is_none() && !args.no_filter {
        tracing::warn!(
            "--model without --threshold: τ = {} is calibrated for the shipped model; `depthmine qanet threshold` gives yours",
            MineOptions::DEFAULT_THRESHOLD
        );
    }
    o.threshold = (!args.no_filter).then_some(args.threshold.unwrap_or(MineOptions::DEFAULT_THRESHOLD));
    if args.rank_by == RankByArg::Fused && args.keep_reconstructions {
        // A frame may change reconstruction at the video's end, after its model was written.
        return Err(CliError::bad_input(anyhow::anyhow!(
            "--rank-by fused cannot be combined with --keep-reconstructions"
        ))
        .into());
    }
    if let Some(fraction) = args.keep_top_fraction {
        o.threshold = args.threshold;
        o.top_fraction = Some(TopFraction {
            fraction,
            scope: match args.rank_per {
                RankPer::Video => RankScope::Video,
                RankPer::Shot => RankScope::Shot,
            },
            by: match args.rank_by {
                RankByArg::Score => RankBy::Score,
                RankByArg::Fused => RankBy::ScoreAndAgreement,
            },
        });
    }
    if args.no_filter {
        o.frame_choice = FrameChoice::MostPoints;
    }
    o.video.max_long_side = (args.max_long_side > 0).then_some(args.max_long_side);
    o.video.allow_any_demuxer = args.allow_any_demuxer;
    let (lo, hi) = args
        .gap
        .split_once(':')
        .with_context(|| format!("--gap {:?} is not MIN:MAX", args.gap))
        .map_err(CliError::bad_input)?;
    o.pairs.gap_min = lo
        .trim()
        .parse()
        .map_err(|_| CliError::bad_input(anyhow::anyhow!("bad --gap {lo:?}")))?;
    o.pairs.gap_max = hi
        .trim()
        .parse()
        .map_err(|_| CliError::bad_input(anyhow::anyhow!("bad --gap {hi:?}")))?;
    o.pairs.frames_per_pair = args.frames_per_pair;
    o.pairs.max_pairs_per_shot = args.max_pairs_per_shot;
    o.pairs.frame_stride = args.frame_stride;
    o.prescreen.min_flow_px = args.min_flow_px;
    o.decode_ahead_frames = args.decode_ahead;
    o.relative.max_pairs_per_image = args.pairs_per_image;
    o.relative.min_depth_ratio = args.depth_ratio;
    o.validate().map_err(|e| CliError::bad_input(anyhow::anyhow!(e)))?;
    Ok(o)
}

/// How a mining run is carried out (not what it computes: none of this enters run.json).
#[derive(Debug, Clone, Copy, Default)]
pub struct RunSettings<'a> {
    /// QANet model file; the shipped model if `None`.
    pub model: Option<&'a PathBuf>,
    /// Worker threads; all cores if `None`.
    pub jobs: Option<usize>,
    /// Progress bars on a terminal.
    pub progress: bool,
    /// Continue a folder without run.json or from another depthmine version.
    pub force_resume: bool,
    /// Write each image's COLMAP model beside it.
    pub keep_reconstructions: bool,
    /// Write every reconstruction's QANet record (`qanet-records/`).
    pub save_records: bool,
}

/// Runs the miner with progress bars (unless hidden) on a pool of `jobs` threads.
pub fn run_miner(
    inputs: &[PathBuf],
    out: &Path,
    options: &MineOptions,
    reconstructor: &Reconstructor,
    settings: RunSettings,
) -> Result<MineSummary> {
    let RunSettings {
        model,
        jobs,
        progress,
        force_resume,
        keep_reconstructions,
        save_records,
    } = settings;
    let device = depthmine_qanet::default_device(false);
    let scorer = Scorer::new(load_model(model, &device)?, device);
    // One SIFT per rayon task: the backend's own threads would oversubscribe the cores.
    depthmine_features::set_backend_threads(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let multi = MultiProgress::with_draw_target(if progress && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let videos = multi.add(ProgressBar::new(inputs.len() as u64));
    videos.set_style(
        ProgressStyle::with_template("videos {bar:30} {pos}/{len} {elapsed_precise} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let pairs = multi.add(ProgressBar::new_spinner());
    let counts = Mutex::new((0u64, 0u64));
    let on_event = |e: MineEvent| match e {
        MineEvent::Started { already_done, .. } => {
            videos.set_position(already_done as u64);
            if already_done > 0 {
                videos.set_message(format!("(resumed: {already_done} already done)"));
            }
        }
        MineEvent::VideoStarted { input } => tracing::info!("mining {}", input.display()),
        MineEvent::PairDone { kept } => {
            if let Ok(mut c) = counts.lock() {
                c.0 += 1;
                c.1 += u64::from(kept);
                pairs.set_message(format!("pairs {} kept {}", c.0, c.1));
                pairs.tick();
            }
        }
        MineEvent::VideoFinished { manifest } => {
            videos.inc(1);
            if let Some(reason) = &manifest.reason {
                tracing::warn!("{}: {reason}", manifest.input);
            }
            for warning in &manifest.warnings {
                tracing::warn!("{}: {warning}", manifest.input);
            }
        }
    };
    let miner = Miner::new(Layout::new(out), options, &scorer, reconstructor)
        .keeping_reconstructions(keep_reconstructions)
        .saving_records(save_records);
    let summary = pool
        .install(|| miner.run(inputs, force_resume, &on_event))
        .map_err(|e| match e {
            // A folder mined with other options, invalid options, a folder another process is
            // writing, ambiguous records: the user's to fix.
            MineError::Options(_)
            | MineError::Format { .. }
            | MineError::Dataset(DatasetError::OptionsChanged { .. } | DatasetError::Locked { .. }) => {
                CliError::bad_input(e.into()).into()
            }
            other => anyhow::Error::from(other),
        })?;
    crate::report::write_report(&miner.layout, &summary.manifests, options.threshold)?;
    videos.finish_and_clear();
    pairs.finish_and_clear();
    Ok(summary)
}

/// The folder's planned pairs by outcome: reconstructed, kept, and rejected per stable code.
/// Mean cross-reconstruction agreement of the reconstructions with a partner, all and split
/// at τ: a GT-free check that the filter keeps the self-consistent ones.
fn print_agreement(manifests: &[depthmine_dataset::manifest::VideoManifest], tau: Option<f64>) -> Result<()> {
    let Some(split) = crate::report::agreement_split(manifests, tau) else {
        return Ok(());
    };
    let mut line = format!(
        "  cross-reconstruction agreement (no GT): {:.3} over {} reconstructions with a partner",
        split.all.mean, split.all.count
    );
    if let Some([above, below]) = split.at_tau {
        let m = |a: crate::report::MeanAgreement| {
            if a.count == 0 {
                "—".to_string()
            } else {
                format!("{:.3}", a.mean)
            }
        };
        let (kept, not_kept) = if split.relative {
            ("kept", "not kept")
        } else {
            ("score ≥ τ", "below")
        };
        line.push_str(&format!(
            "; {kept} {} ({}), {not_kept} {} ({})",
            m(above),
            above.count,
            m(below),
            below.count
        ));
    }
    print_line(&line)
}

fn print_pair_outcomes(manifests: &[depthmine_dataset::manifest::VideoManifest]) -> Result<()> {
    let mut rejected: std::collections::BTreeMap<depthmine_dataset::PairRejection, usize> = Default::default();
    let (mut planned, mut reconstructed, mut kept) = (0, 0, 0);
    for m in manifests {
        planned += m.stats.pairs_planned;
        reconstructed += m.stats.reconstructions;
        kept += m.stats.kept;
        for (why, n) in &m.stats.rejections {
            *rejected.entry(*why).or_insert(0) += n;
        }
    }
    if planned == 0 {
        return Ok(());
    }
    let rejections: Vec<String> = rejected.iter().map(|(why, n)| format!("{why} {n}")).collect();
    print_line(&format!(
        "  pairs: {planned} planned, {reconstructed} reconstructed, {kept} kept; rejected: {}",
        if rejections.is_empty() {
            "none".to_string()
        } else {
            rejections.join(", ")
        }
    ))
}

pub fn print_summary(summary: &MineSummary, out: &Path) -> Result<()> {
    print_line(&format!(
        "{} inputs mined ({} already done), {} failed; {} images, {} relative-depth pairs written",
        summary.processed,
        summary.skipped_done,
        summary.failed.len(),
        summary.images,
        summary.point_pairs
    ))?;
    for (input, reason) in &summary.failed {
        // Most reasons already name the file.
        if reason.starts_with(input.as_str()) {
            print_line(&format!("  failed: {reason}"))?;
        } else {
            print_line(&format!("  failed: {input}: {reason}"))?;
        }
    }
    if summary.temporaries_removed > 0 {
        print_line(&format!(
            "  removed {} temporary files left by an interrupted writer",
            summary.temporaries_removed
        ))?;
    }
    for name in &summary.duplicates {
        print_line(&format!(
            "  duplicate: {name} is an input given before under another name; mined once"
        ))?;
    }
    for bad in &summary.redone {
        print_line(&format!("  redone: {bad}"))?;
    }
    for bad in &summary.dataset.refused {
        print_line(&format!("  left out of the index: {bad}"))?;
    }
    print_pair_outcomes(&summary.manifests)?;
    let tau = depthmine_dataset::RunInfo::read(&depthmine_dataset::Layout::new(out))?.and_then(|r| r.threshold);
    print_agreement(&summary.manifests, tau)?;
    let d = &summary.dataset;
    print_line(&format!(
        "dataset {}: {} inputs ({} failed), {} images, {} pairs; index {}, report {}",
        out.display(),
        d.videos,
        d.failed,
        d.images,
        d.point_pairs,
        out.join("index.csv").display(),
        out.join("report.html").display()
    ))
}

pub fn run(args: &MineArgs) -> Result<ExitStatus> {
    let options = mine_options(args)?;
    let all = expand_inputs(&args.inputs, args.list.as_deref()).map_err(CliError::bad_input)?;
    let shard = shard_of(args.shard.as_deref(), args.shards)?;
    let inputs = select_shard(&all, shard);
    if shard != Shard::ALL {
        tracing::info!(
            "shard {}/{}: {} of {} inputs",
            shard.index,
            shard.count,
            inputs.len(),
            all.len()
        );
    }
    let reconstructor = match &args.reconstructions {
        None => Reconstructor::TwoView,
        Some(path) => {
            let records = ExternalRecords::read(path).map_err(|e| CliError::bad_input(e.into()))?;
            tracing::info!("{} reconstructions from {}", records.len(), path.display());
            Reconstructor::Records(records)
        }
    };
    let summary = run_miner(
        &inputs,
        &args.out,
        &options,
        &reconstructor,
        RunSettings {
            model: args.model.as_ref(),
            jobs: args.jobs,
            progress: !args.no_progress,
            force_resume: args.force_resume,
            keep_reconstructions: args.keep_reconstructions,
            save_records: args.save_records,
        },
    )?;
    print_summary(&summary, &args.out)?;
    Ok(if summary.failed.is_empty() {
        ExitStatus::Success
    } else {
        ExitStatus::SomeInputsFailed
    })
}
