//! QANet training sets: the real pipeline on sampled frame pairs of RGB-D sequences, each
//! reconstruction scored against the depth maps (docs/architecture.md §5).

use std::collections::{BTreeMap, HashMap};
use std::time::Instant;

use depthmine_dataset::{GtQualityRecord, ReconstructionRecord};
use depthmine_features::{
    extract_features, match_features, Backend, FeatureError, FeatureMatch, Features, GrayImage, MatchOptions,
    SiftOptions,
};
use depthmine_geometry::{
    reconstruct_two_view, DepthOrderRule, ImageSize, Match, Reconstruction, Rejection, TwoViewError, TwoViewOptions,
};
use depthmine_groundtruth::{gt_quality, RgbdFrame, RgbdSequence};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::ordered_pairs::ordered_pair_agreement;

/// Options of [`build_training_set`].
#[derive(Debug, Clone, PartialEq)]
pub struct BuildSetOptions {
    /// Pairs sampled per sequence. Default 30.
    pub pairs_per_sequence: usize,
    /// Temporal gap between the frames of a pair, in positions of the sequence's frame list. Default 1..=10.
    pub gap_min: usize,
    /// See `gap_min`.
    pub gap_max: usize,
    /// Seed of the pair sampler (and of RANSAC). Default 0.
    pub seed: u64,
    /// SIFT.
    pub sift: SiftOptions,
    /// Descriptor matching.
    pub matching: MatchOptions,
    /// The two-view engine (its seed is set from `seed`).
    pub two_view: TwoViewOptions,
    /// The SIFT implementation.
    pub backend: Backend,
    /// Which point pairs have a depth order for the records' `gt_quality.ordered_pairs` (the
    /// miner's relative-depth rule; its defaults).
    pub order_rule: DepthOrderRule,
}

impl BuildSetOptions {
    /// The defaults with the SIFT implementation `backend`.
    pub fn new(backend: Backend) -> Self {
        Self {
            pairs_per_sequence: 30,
            gap_min: 1,
            gap_max: 10,
            seed: 0,
            sift: SiftOptions::default(),
            matching: MatchOptions::default(),
            // As mining's (`MineOptions`): a QANet learns the cues of the pipeline that mines.
            two_view: TwoViewOptions::search_only(),
            backend,
            order_rule: DepthOrderRule::default(),
        }
    }
}

/// What one sequence gave.
#[derive(Debug, Clone, Default)]
pub struct SequenceReport {
    /// The sequence's name.
    pub sequence: String,
    /// Its reconstructions with GT quality.
    pub records: Vec<ReconstructionRecord>,
    /// Rejected pairs per reason code (plus `no_gt_quality` when no pair of points was comparable).
    pub rejections: BTreeMap<String, usize>,
    /// A sequence or frame that could not be read: the error, naming the file.
    pub error: Option<String>,
    /// Frame pairs tried.
    pub pairs_attempted: usize,
}

/// The whole set.
#[derive(Debug, Clone, Default)]
pub struct TrainingSet {
    /// One report per sequence.
    pub sequences: Vec<SequenceReport>,
}

impl TrainingSet {
    /// Every record of every sequence.
    pub fn records(&self) -> impl Iterator<Item = &ReconstructionRecord> {
        self.sequences.iter().flat_map(|s| s.records.iter())
    }

    /// Rejected pairs per reason, over every sequence.
    pub fn rejections(&self) -> BTreeMap<String, usize> {
        let mut total = BTreeMap::new();
        for s in &self.sequences {
            for (k, v) in &s.rejections {
                *total.entry(k.clone()).or_insert(0) += v;
            }
        }
        total
    }
}

/// Frame pairs (positions in `ids`), seeded per sequence name, deduplicated, in sampling order.
fn sample_pairs(ids: &[u32], name: &str, options: &BuildSetOptions) -> Vec<(usize, usize)> {
    let mut rng = ChaCha8Rng::seed_from_u64(depthmine_dataset::seed::sequence_seed(options.seed, name));
    let (lo, hi) = (options.gap_min.max(1), options.gap_max.max(options.gap_min.max(1)));
    if ids.len() <= lo {
        return Vec::new();
    }
    let mut pairs = Vec::new();
    let mut attempts = 0;
    while pairs.len() < options.pairs_per_sequence && attempts < 20 * options.pairs_per_sequence {
        attempts += 1;
        let gap = rng.random_range(lo..=hi);
        if gap >= ids.len() {
            continue;
        }
        let i = rng.random_range(0..ids.len() - gap);
        if !pairs.contains(&(i, i + gap)) {
            pairs.push((i, i + gap));
        }
    }
    pairs
}

struct LoadedFrame {
    frame: RgbdFrame,
    features: Features,
    features_ms: f64,
}

/// Why a frame of a training sequence could not be used.
#[derive(Debug, thiserror::Error)]
enum FrameLoadError {
    #[error(transparent)]
    GroundTruth(#[from] depthmine_groundtruth::GroundTruthError),
    #[error(transparent)]
    Features(#[from] FeatureError),
    #[error("{}: colour and depth sizes differ", .0.display())]
    SizesDiffer(std::path::PathBuf),
}

fn load_frame(seq: &dyn RgbdSequence, id: u32, options: &BuildSetOptions) -> Result<LoadedFrame, FrameLoadError> {
    let frame = seq.load(id)?;
    let image = GrayImage::read(&frame.color_path)?;
    if (image.width as usize, image.height as usize) != (frame.depth.width, frame.depth.height) {
        return Err(FrameLoadError::SizesDiffer(frame.color_path.clone()));
    }
    let t = Instant::now();
    let features = extract_features(&image, &options.sift, options.backend)?;
    Ok(LoadedFrame {
        frame,
        features,
        features_ms: t.elapsed().as_secs_f64() * 1e3,
    })
}

/// GT quality of a record from the two frames' depth maps (docs/architecture.md §5), and the GT
/// agreement of the point pairs `rule` orders ([`ordered_pair_agreement`]).
pub fn gt_quality_of(
    record: &ReconstructionRecord,
    a: &RgbdFrame,
    b: &RgbdFrame,
    rule: &DepthOrderRule,
) -> Option<GtQualityRecord> {
    let nan = f64::NAN;
    let gt1: Vec<f64> = record
        .points
        .iter()
        .map(|p| f64::from(a.depth.at_nearest(p.x1, p.y1)))
        .collect();
    let gt2: Vec<f64> = record
        .points
        .iter()
        .map(|p| f64::from(b.depth.at_nearest(p.x2, p.y2)))
        .collect();
    let rec1: Vec<f64> = record.points.iter().map(|p| p.depth1.unwrap_or(nan)).collect();
    let rec2: Vec<f64> = record.points.iter().map(|p| p.depth2.unwrap_or(nan)).collect();
    let q = gt_quality(&gt1, &rec1, &gt2, &rec2)?;
    let ordered = [
        ordered_pair_agreement(record, 0, &gt1, rule),
        ordered_pair_agreement(record, 1, &gt2, rule),
    ];
    Some(GtQualityRecord {
        q1: q.q1,
        q2: q.q2,
        mean: q.mean,
        ordered_pairs: ordered
            .iter()
            .all(|o| o.comparable > 0)
            .then(|| ordered.iter().filter_map(|o| o.fraction()).sum::<f64>() / 2.0),
    })
}

/// The pixel correspondences of feature matches between `a` and `b`.
pub fn matches_between(a: &Features, b: &Features, found: &[FeatureMatch]) -> Vec<Match> {
    found
        .iter()
        .map(|m| {
            let (p, q) = (&a.keypoints[m.index1], &b.keypoints[m.index2]);
            Match::new(f64::from(p.x), f64::from(p.y), f64::from(q.x), f64::from(q.y))
        })
        .collect()
}

/// A reconstructed frame pair: the record QANet scores, and the geometry it was made from
/// (for exports such as a COLMAP model; callers that only score drop it).
#[derive(Debug, Clone)]
pub struct PairReconstruction {
    /// The record (points in match order, cues, times).
    pub record: ReconstructionRecord,
    /// The two-view reconstruction: pose, focal length, 3D points.
    pub reconstruction: Reconstruction,
    /// The matches it was made from (`reconstruction`'s points index into them).
    pub matches: Vec<Match>,
}

/// Matches two frames' features and reconstructs them: the one path from features to a
/// [`ReconstructionRecord`] that training sets and the miner share. Fewer than `min_matches`
/// matches is a `too_few_matches` rejection before the engine runs. The record has its matching
/// and two-view times; the caller adds the feature times. A matching failure is the outer error.
pub fn reconstruct_features(
    a: &Features,
    b: &Features,
    sequence: String,
    frames: [u32; 2],
    matching: &MatchOptions,
    two_view: &TwoViewOptions,
    min_matches: usize,
) -> Result<Result<PairReconstruction, TwoViewError>, FeatureError> {
    let t = Instant::now();
    let found = match_features(a, b, matching)?;
    let matching_ms = t.elapsed().as_secs_f64() * 1e3;
    if found.len() < min_matches {
        return Ok(Err(TwoViewError::Rejected(Rejection::TooFewMatches {
            found: found.len(),
            required: min_matches,
        })));
    }
    let matches = matches_between(a, b, &found);
    Ok(
        reconstruct_two_view(&matches, ImageSize::new(a.width, a.height), two_view).map(|reconstruction| {
            let mut record = reconstruction.to_record(sequence, frames, &matches);
            record.timings_ms.matching = matching_ms;
            PairReconstruction {
                record,
                reconstruction,
                matches,
            }
        }),
    )
}

fn process_sequence(seq: &dyn RgbdSequence, options: &BuildSetOptions, on_pair: &(dyn Fn() + Sync)) -> SequenceReport {
    let name = seq.name();
    let mut report = SequenceReport {
        sequence: name.clone(),
        ..Default::default()
    };
    let ids = seq.frame_ids();
    let pairs = sample_pairs(&ids, &name, options);
    let mut cache: HashMap<usize, LoadedFrame> = HashMap::new();
    let scenario = seq.scenario();
    for (i, j) in pairs {
        report.pairs_attempted += 1;
        for k in [i, j] {
            if let std::collections::hash_map::Entry::Vacant(slot) = cache.entry(k) {
                match load_frame(seq, ids[k], options) {
                    Ok(f) => {
                        slot.insert(f);
                    }
                    Err(e) => {
                        report.error = Some(e.to_string());
                        return report;
                    }
                }
            }
        }
        let (a, b) = (&cache[&i], &cache[&j]);
        let mut two_view = options.two_view;
        two_view.fundamental.ransac.seed = options.seed;
        let outcome = match reconstruct_features(
            &a.features,
            &b.features,
            name.clone(),
            [ids[i], ids[j]],
            &options.matching,
            &two_view,
            0,
        ) {
            Ok(o) => o,
            Err(e) => {
                report.error = Some(e.to_string());
                return report;
            }
        };
        match outcome {
            Ok(PairReconstruction { mut record, .. }) => {
                record.timings_ms.features = a.features_ms + b.features_ms;
                record.scenario = scenario.clone();
                match gt_quality_of(&record, &a.frame, &b.frame, &options.order_rule) {
                    Some(q) => {
                        record.gt_quality = Some(q);
                        report.records.push(record);
                    }
                    None => *report.rejections.entry("no_gt_quality".into()).or_insert(0) += 1,
                }
            }
            Err(TwoViewError::Rejected(why)) => *report.rejections.entry(why.code().into()).or_insert(0) += 1,
            Err(TwoViewError::Input(e)) => *report.rejections.entry(format!("input: {e}")).or_insert(0) += 1,
        }
        on_pair();
    }
    report
}

/// Builds a training set from `sequences` (in parallel across sequences; the result is in
/// the order of `sequences` and does not depend on the thread count). `on_pair` is called
/// after each pair, for progress display.
pub fn build_training_set(
    sequences: &[Box<dyn RgbdSequence>],
    options: &BuildSetOptions,
    on_pair: &(dyn Fn() + Sync),
) -> TrainingSet {
    let sequences = sequences
        .par_iter()
        .map(|s| process_sequence(s.as_ref(), options, on_pair))
        .collect();
    TrainingSet { sequences }
}
