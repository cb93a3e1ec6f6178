//! `depthmine qanet build-set`: a QANet training set (one JSON record per reconstruction).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use depthmine_groundtruth::{
    FlyingThingsSequence, MiddleburySequence, PairSequence, PinholeIntrinsics, RgbdSequence, SevenScenesSequence,
    SimpleSequence, TumSequence,
};
use depthmine_pipeline::{build_training_set, BuildSetOptions, TrainingSet};
use indicatif::{ProgressBar, ProgressStyle};

use crate::commands::features_args::FeatureArgs;
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;
use depthmine_plot::{histogram, histogram_chart};

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Format {
    Tum,
    #[value(name = "7scenes")]
    SevenScenes,
    Middlebury,
    Flyingthings,
    Simple,
    /// Two-frame folders (img/dep/pose_{prev,curr} or rgb/depth_{1,2}), e.g. TUM pairs.
    Pair,
}

#[derive(Debug, Args)]
pub struct BuildSetArgs {
    /// Sequence folders (one sequence each).
    #[arg(long, required = true, num_args = 1..)]
    pub rgbd: Vec<PathBuf>,
    #[arg(long, value_enum, default_value = "tum")]
    pub format: Format,
    #[arg(long, default_value_t = 30)]
    pub pairs_per_sequence: usize,
    /// Temporal gap of a pair in frames, MIN:MAX.
    #[arg(long, default_value = "1:10")]
    pub gap: String,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output JSON-lines file (written atomically); a summary and a quality histogram (SVG) go beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Intrinsics `fx,fy,cx,cy` for layouts that do not carry them (simple without intrinsics.txt, TUM).
    #[arg(long)]
    pub intrinsics: Option<String>,
    /// Metres per depth unit for the simple layout.
    #[arg(long, default_value_t = 0.001)]
    pub depth_scale: f32,
    /// Worker threads (sequences in parallel); 0 = all cores.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Hide the progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Refine focal and pose on the matches near F after the focal search (the default of
    /// `two-view` and `reconstruct`; off here: the shipped QANet learned the search's cues).
    #[arg(long)]
    pub pose_refinement: bool,
    #[command(flatten)]
    pub features: FeatureArgs,
}

fn parse_gap(s: &str) -> Result<(usize, usize)> {
    let (a, b) = s.split_once(':').with_context(|| format!("gap {s:?} is not MIN:MAX"))?;
    let (a, b): (usize, usize) = (a.parse().context("gap MIN")?, b.parse().context("gap MAX")?);
    if a == 0 || a > b {
        bail!("gap {s:?}: need 1 ≤ MIN ≤ MAX");
    }
    Ok((a, b))
}

fn parse_intrinsics(s: &str) -> Result<PinholeIntrinsics> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse())
        .collect::<Result<_, _>>()
        .with_context(|| format!("intrinsics {s:?}"))?;
    match v.as_slice() {
        [fx, fy, cx, cy] => Ok(PinholeIntrinsics::new(*fx, *fy, *cx, *cy)),
        _ => bail!("intrinsics {s:?}: expected fx,fy,cx,cy"),
    }
}

fn open(dir: &Path, format: Format, k: Option<PinholeIntrinsics>, depth_scale: f32) -> Result<Box<dyn RgbdSequence>> {
    Ok(match format {
        Format::Tum => Box::new(TumSequence::open(dir, k)?),
        Format::SevenScenes => Box::new(SevenScenesSequence::open(dir)?),
        Format::Middlebury => Box::new(MiddleburySequence::open(dir)?),
        Format::Flyingthings => Box::new(FlyingThingsSequence::open(dir)?),
        Format::Pair => Box::new(PairSequence::open(dir, k)?),
        Format::Simple => match k {
            Some(k) => Box::new(SimpleSequence::open(dir, k, depth_scale)?),
            None => Box::new(SimpleSequence::open_with_sidecar(dir, depth_scale)?),
        },
    })
}

pub fn run(args: &BuildSetArgs) -> Result<ExitStatus> {
    let (gap_min, gap_max) = parse_gap(&args.gap).map_err(CliError::bad_input)?;
    let k = args
        .intrinsics
        .as_deref()
        .map(parse_intrinsics)
        .transpose()
        .map_err(CliError::bad_input)?;
    let mut sequences = Vec::new();
    let mut unreadable = Vec::new();
    for dir in &args.rgbd {
        match open(dir, args.format, k, args.depth_scale) {
            Ok(s) => sequences.push(s),
            Err(e) => {
                tracing::warn!("skipping {}: {e:#}", dir.display());
                unreadable.push((dir.display().to_string(), format!("{e:#}")));
            }
        }
    }
    if sequences.is_empty() {
        bail!(CliError::bad_input(anyhow::anyhow!(
            "no readable sequence among {} folders",
            args.rgbd.len()
        )));
    }
    let mut options = BuildSetOptions::new(args.features.backend()?);
    options.pairs_per_sequence = args.pairs_per_sequence;
    options.gap_min = gap_min;
    options.gap_max = gap_max;
    options.seed = args.seed;
    options.sift = args.features.sift_options();
    options.matching = args.features.match_options();
    options.two_view.refinement.enabled = args.pose_refinement;
    // Parallelism is across sequences; one SIFT thread each keeps the cores busy without oversubscription.
    depthmine_features::set_backend_threads(1);
    let total = (sequences.len() * args.pairs_per_sequence) as u64;
    let bar = if args.no_progress {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total)
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} pairs ({per_sec}, eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs)
        .build()
        .context("thread pool")?;
    let set = pool.install(|| build_training_set(&sequences, &options, &|| bar.inc(1)));
    bar.finish_and_clear();
    let seconds = t.elapsed().as_secs_f64();
    write_outputs(args, &set, &unreadable, seconds)?;
    Ok(ExitStatus::Success)
}

fn write_outputs(args: &BuildSetArgs, set: &TrainingSet, unreadable: &[(String, String)], seconds: f64) -> Result<()> {
    let mut text = String::new();
    for r in set.records() {
        text.push_str(&serde_json::to_string(r)?);
        text.push('\n');
    }
    depthmine_dataset::write_atomically(&args.out, text.as_bytes())?;
    let qualities: Vec<f64> = set.records().filter_map(|r| r.gt_quality.map(|q| q.mean)).collect();
    let bins = histogram(&qualities, 20, 0.0, 1.0);
    let mut per_scenario: BTreeMap<String, (usize, f64)> = BTreeMap::new();
    for r in set.records() {
        if let (Some(s), Some(q)) = (&r.scenario, r.gt_quality) {
            let e = per_scenario.entry(s.clone()).or_insert((0, 0.0));
            e.0 += 1;
            e.1 += q.mean;
        }
    }
    let attempted: usize = set.sequences.iter().map(|s| s.pairs_attempted).sum();
    let mut failures: Vec<serde_json::Value> = unreadable
        .iter()
        .map(|(p, e)| serde_json::json!({"input": p, "reason": e}))
        .collect();
    failures.extend(set.sequences.iter().filter_map(|s| {
        s.error
            .as_ref()
            .map(|e| serde_json::json!({"input": s.sequence, "reason": e}))
    }));
    let below = qualities.iter().filter(|&&q| q < 0.8).count();
    let above = qualities.iter().filter(|&&q| q > 0.95).count();
    let summary = serde_json::json!({
        "records": qualities.len(),
        "pairs_attempted": attempted,
        "rejections": set.rejections(),
        "failures": failures,
        "seconds": seconds,
        "share_below_0_8": below as f64 / qualities.len().max(1) as f64,
        "share_above_0_95": above as f64 / qualities.len().max(1) as f64,
        "histogram": bins.iter().map(|b| serde_json::json!({"from": b.0, "to": b.1, "count": b.2})).collect::<Vec<_>>(),
        "per_scenario": per_scenario.iter().map(|(k, (n, sum))| (k.clone(), serde_json::json!({"records": n, "mean_quality": sum / *n as f64}))).collect::<BTreeMap<_, _>>(),
    });
    let stem = args.out.with_extension("");
    let summary_path = PathBuf::from(format!("{}.summary.json", stem.display()));
    depthmine_dataset::write_atomically(&summary_path, serde_json::to_string_pretty(&summary)?.as_bytes())?;
    let svg_path = PathBuf::from(format!("{}.quality.svg", stem.display()));
    let chart = histogram_chart(
        "GT quality of the reconstructions",
        "GT quality (mean of both views)",
        &qualities,
        20,
        Some((0.0, 1.0)),
        None,
    )?;
    depthmine_dataset::write_atomically(&svg_path, chart.svg.as_bytes())?;
    depthmine_dataset::write_atomically(&svg_path.with_extension("png"), &chart.png)?;
    let max = bins.iter().map(|b| b.2).max().unwrap_or(1).max(1);
    let mut out = format!(
        "{} reconstructions from {attempted} pairs of {} sequences in {seconds:.1} s -> {}\nrejected: {:?}\nGT quality: {:.1} % below 0.8, {:.1} % above 0.95\n",
        qualities.len(),
        set.sequences.len(),
        args.out.display(),
        set.rejections(),
        100.0 * below as f64 / qualities.len().max(1) as f64,
        100.0 * above as f64 / qualities.len().max(1) as f64
    );
    for (from, to, count) in &bins {
        out.push_str(&format!(
            "  {from:.2}–{to:.2} {:>6} {}\n",
            count,
            "#".repeat(count * 50 / max)
        ));
    }
    if !per_scenario.is_empty() {
        out.push_str("per scenario (records, mean GT quality):\n");
        for (k, (n, sum)) in &per_scenario {
            out.push_str(&format!("  {k:<22} {n:>6} {:.3}\n", sum / *n as f64));
        }
    }
    out.push_str(&format!(
        "summary: {}, histogram: {}",
        summary_path.display(),
        svg_path.display()
    ));
    print_line(&out)
}
