//! One video through the miner: pass 1 finds the shots, the pairs are planned, pass 2 decodes
//! again and streams frames through features → matches → two-view → QANet → relative depth,
//! holding only the frames a pending pair still needs.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use depthmine_features::{extract_features, Features, GrayImage};
use depthmine_geometry::{ReconstructionRecord, TwoViewError};
use depthmine_pipeline::reconstruct_features;
use depthmine_video::{open_input, Frame, FrameSource, ShotDetector};
use rayon::prelude::*;

use crate::dataset::Layout;
use crate::error::MineError;
use crate::external::{ExternalRecords, Reconstructor};
use crate::manifest::{pair_timings, ImageRecord, PairTimings, ShotRange, VideoManifest};
use crate::options::{FrameChoice, MineOptions};
use crate::plan::{plan_pairs, FramePair};
use crate::relative_depth::sample_relative_pairs;
use crate::run::Scorer;
use depthmine_dataset::write_npy_f32;
use depthmine_dataset::{salt, sha256_hex, write_atomically};

/// What every pair of one video shares.
#[derive(Clone, Copy)]
struct PairContext<'a> {
    input: &'a Path,
    video_id: &'a str,
    video_seed: u64,
    options: &'a MineOptions,
    reconstructor: &'a Reconstructor,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

struct Held {
    frame: Frame,
    features: Option<Features>,
    features_ms: f64,
}

/// The best kept reconstruction a frame is in so far.
struct Candidate {
    score: f64,
    /// What [`FrameChoice`] ranks by: the score or the number of points.
    rank: f64,
    record: Arc<ReconstructionRecord>,
    view: usize,
    paired_frame: usize,
    timings: PairTimings,
}

enum PairOutcome {
    Rejected(String),
    Reconstructed(Box<ReconstructionRecord>, PairTimings),
}

/// A pair's record from an external file, checked against the frames it must describe.
fn external_pair(
    pair: FramePair,
    held: &BTreeMap<usize, Held>,
    input: &Path,
    records: &ExternalRecords,
) -> PairOutcome {
    let Some(record) = records.get(input, pair.first, pair.second) else {
        return PairOutcome::Rejected("not_in_records".into());
    };
    let size = held.get(&pair.first).map(|h| h.frame.size);
    if size.is_none_or(|s| (s.width, s.height) != (record.width, record.height)) {
        return PairOutcome::Rejected("records_size_mismatch".into());
    }
    PairOutcome::Reconstructed(Box::new(record.clone()), pair_timings(record))
}

fn reconstruct_pair(pair: FramePair, held: &BTreeMap<usize, Held>, context: &PairContext) -> PairOutcome {
    let (Some(a), Some(b)) = (held.get(&pair.first), held.get(&pair.second)) else {
        return PairOutcome::Rejected("frame_unavailable".into());
    };
    let PairContext {
        input,
        video_id,
        video_seed,
        options,
        reconstructor,
    } = *context;
    if let Reconstructor::Records(records) = reconstructor {
        return external_pair(pair, held, input, records);
    }
    let (Some(fa), Some(fb)) = (&a.features, &b.features) else {
        return PairOutcome::Rejected("features_failed".into());
    };
    let seed = video_seed ^ (pair.first as u64).wrapping_mul(0x2545_f491_4f6c_dd1d) ^ pair.second as u64;
    let outcome = reconstruct_features(
        fa,
        fb,
        video_id.to_string(),
        [pair.first as u32, pair.second as u32],
        &options.matching,
        &options.two_view.with_seed(seed),
        options.pairs.min_matches,
    );
    match outcome {
        Err(_) => PairOutcome::Rejected("matching_failed".into()),
        Ok(Ok(mut record)) => {
            record.timings_ms.features = a.features_ms + b.features_ms;
            let timings = pair_timings(&record);
            PairOutcome::Reconstructed(Box::new(record), timings)
        }
        Ok(Err(TwoViewError::Rejected(why))) => PairOutcome::Rejected(why.code().into()),
        Ok(Err(TwoViewError::Input(_))) => PairOutcome::Rejected("invalid_input".into()),
    }
}

/// Pass 1: the shots and the frame count (or why the input cannot be read).
fn scan(input: &Path, options: &MineOptions) -> Result<(Vec<depthmine_video::Shot>, usize, u32, u32), String> {
    let mut source = open_input(input, &options.video).map_err(|e| e.to_string())?;
    let size = source.size();
    let mut detector = ShotDetector::new(options.shots);
    let mut frames = 0;
    loop {
        match source.next_frame() {
            Ok(Some(f)) => {
                detector.push(&f);
                frames += 1;
            }
            Ok(None) => break,
            Err(e) if frames == 0 => return Err(e.to_string()),
            // A stream that breaks mid-way is used up to the break (as a player shows it).
            Err(_) => break,
        }
    }
    Ok((detector.finish(), frames, size.width, size.height))
}

/// Mines one input into `layout` and returns its manifest (not yet written: the caller writes
/// it last). Input problems give a `Failed` manifest; only output errors are `Err`.
pub fn mine_video(
    input: &Path,
    layout: &Layout,
    options: &MineOptions,
    scorer: &Scorer,
    reconstructor: &Reconstructor,
    on_pair: &(dyn Fn(bool) + Sync),
) -> Result<VideoManifest, MineError> {
    let start = Instant::now();
    let video_id = Layout::video_id(input);
    let input_text = input.to_string_lossy().into_owned();
    let mut manifest = VideoManifest::new(input_text.clone(), video_id.clone());
    // Seeded by the file name, not the folder: the same clip samples the same pairs wherever
    // it is stored (the video id, which must be unique, also hashes the folder).
    let file_name = input
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let video_seed = options.seed ^ salt(&file_name);

    let t = Instant::now();
    let (shots, frames, width, height) = match scan(input, options) {
        Ok(s) => s,
        Err(reason) => return Ok(manifest.failed(reason)),
    };
    let stats = &mut manifest.stats;
    stats.timings_ms.shots = ms(t);
    stats.frames_decoded = frames;
    (stats.width, stats.height) = (width, height);
    if frames == 0 {
        return Ok(manifest.failed(format!("{input_text}: no decodable video frame")));
    }
    if frames == 1 {
        return Ok(manifest.failed(format!("{input_text}: a single frame, so no frame pair")));
    }
    stats.shots = shots
        .iter()
        .map(|s| ShotRange {
            start: s.start,
            end: s.end,
        })
        .collect();
    let pairs = plan_pairs(&shots, &options.pairs, video_seed);
    stats.pairs_planned = pairs.len();
    stats.pairs = pairs.clone();
    if pairs.is_empty() {
        manifest.reason = Some(format!(
            "no shot is longer than the smallest pair gap ({} frames)",
            options.pairs.gap_min
        ));
        manifest.stats.timings_ms.total = ms(start);
        return Ok(manifest);
    }
    layout.clear_video(&video_id)?;

    // Frame → the last frame it is paired with (it can be dropped once that pair is done).
    let mut last_use: BTreeMap<usize, usize> = BTreeMap::new();
    for p in &pairs {
        for (f, other) in [(p.first, p.second), (p.second, p.first)] {
            let e = last_use.entry(f).or_insert(other);
            *e = (*e).max(other);
        }
    }
    let mut source: Box<dyn FrameSource> = match open_input(input, &options.video) {
        Ok(s) => s,
        Err(e) => return Ok(manifest.failed(e.to_string())),
    };
    let context = PairContext {
        input,
        video_id: &video_id,
        video_seed,
        options,
        reconstructor,
    };
    // External records need the frames (to write them), not their features.
    let need_features = matches!(reconstructor, Reconstructor::TwoView);
    let mut held: BTreeMap<usize, Held> = BTreeMap::new();
    let mut pending: Vec<Frame> = Vec::new();
    let mut best: HashMap<usize, Candidate> = HashMap::new();
    let mut next_pair = 0;
    let block = options.block_frames.max(1);
    let mut eof = false;
    while !eof {
        let t = Instant::now();
        match source.next_frame() {
            Ok(Some(f)) if last_use.contains_key(&f.index) => pending.push(f),
            Ok(Some(_)) => {}
            Ok(None) | Err(_) => eof = true,
        }
        manifest.stats.timings_ms.decode += ms(t);
        if pending.len() < block && !eof {
            continue;
        }
        // Features of the block, in parallel.
        let extracted: Vec<(Frame, Option<Features>, f64)> = std::mem::take(&mut pending)
            .into_par_iter()
            .map(|frame| {
                let t = Instant::now();
                if !need_features {
                    return (frame, None, 0.0);
                }
                let features = GrayImage::from_rgb8_strided(
                    frame.size.width,
                    frame.size.height,
                    &frame.rgb,
                    3 * frame.size.width as usize,
                    &input_text,
                )
                .and_then(|g| extract_features(&g, &options.sift, options.backend))
                .ok();
                (frame, features, ms(t))
            })
            .collect();
        for (frame, features, features_ms) in extracted {
            manifest.stats.timings_ms.features += features_ms;
            manifest.stats.frames_with_features += usize::from(features.is_some());
            held.insert(
                frame.index,
                Held {
                    frame,
                    features,
                    features_ms,
                },
            );
        }
        let latest = if eof {
            usize::MAX
        } else {
            held.keys().next_back().copied().unwrap_or(0)
        };
        // Every pair whose later frame has arrived.
        let ready_end = next_pair + pairs[next_pair..].iter().take_while(|p| p.second <= latest).count();
        let ready = &pairs[next_pair..ready_end];
        next_pair = ready_end;
        let outcomes: Vec<PairOutcome> = ready
            .par_iter()
            .map(|&p| reconstruct_pair(p, &held, &context))
            .collect();
        let mut records = Vec::new();
        let mut record_pairs = Vec::new();
        for (p, o) in ready.iter().zip(outcomes) {
            let s = &mut manifest.stats;
            match o {
                PairOutcome::Rejected(code) => {
                    *s.rejections.entry(code).or_insert(0) += 1;
                    on_pair(false);
                }
                PairOutcome::Reconstructed(r, timings) => {
                    s.timings_ms.matching += timings.matching;
                    s.timings_ms.two_view += timings.two_view;
                    records.push(*r);
                    record_pairs.push((*p, timings));
                }
            }
        }
        if !records.is_empty() {
            let t = Instant::now();
            let scores = scorer.score(&records);
            let scoring = ms(t);
            manifest.stats.timings_ms.scoring += scoring;
            let per = scoring / records.len() as f64;
            for ((record, (p, mut timings)), score) in records.into_iter().zip(record_pairs).zip(scores) {
                let s = &mut manifest.stats;
                s.reconstructions += 1;
                s.scores.push(score);
                timings.scoring = per;
                let keep = options.threshold.is_none_or(|tau| score >= tau);
                on_pair(keep);
                if !keep {
                    continue;
                }
                s.kept += 1;
                let rank = match options.frame_choice {
                    FrameChoice::BestScore => score,
                    FrameChoice::MostPoints => record.points.len() as f64,
                };
                let record = Arc::new(record);
                for (view, frame, other) in [(0, p.first, p.second), (1, p.second, p.first)] {
                    if best.get(&frame).is_none_or(|c| rank > c.rank) {
                        best.insert(
                            frame,
                            Candidate {
                                score,
                                rank,
                                record: Arc::clone(&record),
                                view,
                                paired_frame: other,
                                timings,
                            },
                        );
                    }
                }
            }
        }
        // Frames no pending pair needs any more: write the kept ones, drop all.
        let done: Vec<usize> = held
            .keys()
            .copied()
            .filter(|f| last_use.get(f).is_none_or(|&l| l <= latest))
            .collect();
        let finished: Vec<(Held, Candidate)> = done
            .iter()
            .filter_map(|f| {
                let h = held.remove(f)?;
                best.remove(f).map(|c| (h, c))
            })
            .collect();
        let t = Instant::now();
        let written: Vec<Result<Option<ImageRecord>, MineError>> = finished
            .par_iter()
            .map(|(h, c)| {
                write_image(
                    layout,
                    &video_id,
                    &input_text,
                    h,
                    c,
                    options,
                    video_seed,
                    &scorer.model_sha256,
                )
            })
            .collect();
        manifest.stats.timings_ms.writing += ms(t);
        for w in written {
            if let Some(r) = w? {
                manifest.stats.images += 1;
                manifest.stats.point_pairs += r.num_pairs;
                manifest.images.push(r);
            }
        }
    }
    manifest.images.sort_by_key(|r| r.frame);
    if manifest.images.is_empty() {
        let s = &manifest.stats;
        let rejected: Vec<String> = s.rejections.iter().map(|(k, v)| format!("{k} {v}")).collect();
        manifest.reason = Some(format!(
            "no image kept: {} pairs, {} reconstructed, {} kept; rejected: {}",
            s.pairs_planned,
            s.reconstructions,
            s.kept,
            if rejected.is_empty() {
                "none".into()
            } else {
                rejected.join(", ")
            }
        ));
    }
    manifest.stats.timings_ms.total = ms(start);
    Ok(manifest)
}

#[allow(clippy::too_many_arguments)]
fn write_image(
    layout: &Layout,
    video_id: &str,
    input: &str,
    held: &Held,
    c: &Candidate,
    options: &MineOptions,
    video_seed: u64,
    model_sha256: &str,
) -> Result<Option<ImageRecord>, MineError> {
    let frame = &held.frame;
    let seed = video_seed ^ (frame.index as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15).rotate_left(17);
    let pairs = sample_relative_pairs(&c.record, c.view, &options.relative, seed);
    if pairs.len() < options.relative.min_pairs_per_image.max(1) {
        return Ok(None);
    }
    let (w, h) = (frame.size.width, frame.size.height);
    let n = pairs.len();
    let mut data = vec![0f32; 5 * n];
    for (k, p) in pairs.iter().enumerate() {
        for (row, v) in p.normalized(w, h).into_iter().enumerate() {
            data[row * n + k] = v;
        }
    }
    let npy = write_npy_f32(&[5, n], &data);
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, options.jpeg_quality)
        .encode(&frame.rgb, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| MineError::Format {
            path: layout.path(&Layout::image_rel(video_id, frame.index)),
            message: format!("JPEG encoding failed: {e}"),
        })?;
    let image_path = Layout::image_rel(video_id, frame.index);
    let annotation_path = Layout::annotation_rel(video_id, frame.index);
    write_atomically(&layout.path(&image_path), &jpeg)?;
    write_atomically(&layout.path(&annotation_path), &npy)?;
    let record = &c.record;
    Ok(Some(ImageRecord {
        image_path,
        annotation_path,
        video: input.to_string(),
        video_id: video_id.to_string(),
        frame: frame.index,
        paired_frame: c.paired_frame,
        score: c.score,
        focal_px: record.focal_px,
        focal_observable: record.focal_observable,
        num_matches: record.num_matches,
        num_inliers: record.points.len(),
        num_pairs: n,
        width: w,
        height: h,
        timings_ms: c.timings,
        annotation_sha256: sha256_hex(&npy),
        depthmine_version: env!("CARGO_PKG_VERSION").to_string(),
        model_sha256: model_sha256.to_string(),
    }))
}
