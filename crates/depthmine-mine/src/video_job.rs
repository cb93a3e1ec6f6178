//! One video through the miner: pass 1 finds the shots, the pairs are planned, pass 2 decodes
//! again and streams frames through features → matches → two-view → QANet → the choice per
//! frame → relative depth, holding only the frames a pending pair still needs
//! ([`FrameWindow`]). Problems that do not stop the video (a stream that breaks part-way, SIFT
//! failing on a frame) are reported in the manifest's `warnings`.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use depthmine_dataset::manifest::{ImageRecord, PairTimings, ShotRange, VideoManifest};
use depthmine_dataset::{seed, Layout, ReconstructionRecord};
use depthmine_features::{extract_features, FeatureError, Features, GrayImage};
use depthmine_qanet::{ConsistencyAccumulator, ConsistencyOptions};
use depthmine_video::{open_input, Frame, FrameSize, FrameSource, Shot, ShotDetector, VideoError};
use rayon::prelude::*;

use crate::error::MineError;
use crate::external::Reconstructor;
use crate::frame_choice::{BestPerFrame, Candidate};
use crate::frame_window::{FrameWindow, HeldFrame, PairSchedule};
use crate::image_writer::{write_alternative, write_image, VideoOutput};
use crate::miner::Miner;
use crate::options::RankBy;
use crate::pair_job::{reconstruct_pair, PairContext, PairGeometry, PairOutcome};
use crate::plan::{plan_pairs, FramePair};
use crate::record_sink::RecordSink;
use crate::relative_rule::apply_top_fraction;

/// Opens the frames of one input, once per pass.
pub type OpenSource<'s> = &'s (dyn Fn() -> Result<Box<dyn FrameSource>, VideoError> + Sync);

/// At most this many warnings per manifest; the rest are counted.
const MAX_WARNINGS: usize = 20;

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// What pass 1 found.
pub struct VideoScan {
    /// The shots, in order.
    pub shots: Vec<Shot>,
    /// Frames decoded.
    pub frames: usize,
    /// Their working size.
    pub size: FrameSize,
    /// The error that ended decoding before the end of the stream, if one did.
    pub stopped_by: Option<VideoError>,
}

/// Pass 1: the shots and the frame count. A stream that breaks after its first frame is used
/// up to the break (as a player shows it); one that gives no frame at all is an error.
pub fn scan(source: &mut dyn FrameSource, options: &depthmine_video::ShotOptions) -> Result<VideoScan, VideoError> {
    let size = source.size();
    let mut detector = ShotDetector::new(*options);
    let mut frames = 0;
    let mut stopped_by = None;
    loop {
        match source.next_preview() {
            Ok(Some(f)) => {
                detector.push(&f);
                frames += 1;
            }
            Ok(None) => break,
            Err(e) if frames == 0 => return Err(e),
            Err(e) => {
                stopped_by = Some(e);
                break;
            }
        }
    }
    Ok(VideoScan {
        shots: detector.finish(),
        frames,
        size,
        stopped_by,
    })
}

/// Adds a warning to the manifest (the first [`MAX_WARNINGS`]; later ones are counted).
fn warn(manifest: &mut VideoManifest, suppressed: &mut usize, text: String) {
    if manifest.warnings.len() < MAX_WARNINGS {
        manifest.warnings.push(text);
    } else {
        *suppressed += 1;
    }
}

impl Miner<'_> {
    /// Mines one input into the dataset folder and returns its manifest (not yet written: the
    /// caller writes it last). Input problems give a `Failed` manifest; only output errors are
    /// `Err`.
    pub fn mine_video(&self, input: &Path, on_pair: &(dyn Fn(bool) + Sync)) -> Result<VideoManifest, MineError> {
        let video = self.options.video;
        self.mine_source(input, &|| open_input(input, &video), on_pair)
    }

    /// [`Miner::mine_video`] with the frames from `open` (called once per pass) instead of
    /// the file: `input` names the video (its id and seed) but is not read.
    pub fn mine_source(
        &self,
        input: &Path,
        open: OpenSource,
        on_pair: &(dyn Fn(bool) + Sync),
    ) -> Result<VideoManifest, MineError> {
        let start = Instant::now();
        let video_id = Layout::video_id(input);
        let input_text = input.to_string_lossy().into_owned();
        let mut manifest = VideoManifest::new(input_text.clone(), video_id.clone());
        let file_name = input.file_name().map(|n| n.to_string_lossy().into_owned());
        let video_seed = seed::video_seed(self.options.seed, &file_name.unwrap_or_default());
        let t = Instant::now();
        let scanned = match open().and_then(|mut source| scan(source.as_mut(), &self.options.shots)) {
            Ok(s) => s,
            Err(e) => return Ok(manifest.failed(e.to_string())),
        };
        let Some(pairs) = self.plan(&mut manifest, &scanned, video_seed, ms(t)) else {
            manifest.stats.timings_ms.total = ms(start);
            return Ok(manifest);
        };
        self.layout.clear_video(&video_id)?;
        let mut source = match open() {
            Ok(s) => s,
            Err(e) => return Ok(manifest.failed(e.to_string())),
        };
        let input_records = match self.reconstructor {
            Reconstructor::Records(records) => Some(records.of_input(input, &video_id)),
            Reconstructor::TwoView => None,
        };
        let mut pass = VideoPass {
            context: PairContext {
                video_id: &video_id,
                video_seed,
                options: self.options,
                records: input_records.as_ref(),
                keep_geometry: self.keep_reconstructions,
            },
            output: VideoOutput {
                layout: &self.layout,
                video_id: &video_id,
                input: &input_text,
                video_seed,
                model_sha256: self.scorer.model_sha256(),
            },
            miner: self,
            window: FrameWindow::new(&pairs),
            schedule: PairSchedule::new(pairs),
            best: {
                let best = BestPerFrame::new(self.options.frame_choice);
                // A fused rank is not monotone in the score: a frame may need another candidate.
                match self.options.top_fraction {
                    Some(t) if t.by != RankBy::Score => best.keeping_others(),
                    _ => best,
                }
            },
            alternatives: HashMap::new(),
            consistency: ConsistencyAccumulator::new(ConsistencyOptions::default()),
            records: self
                .save_records
                .then(|| RecordSink::create(&self.layout.path(&Layout::qanet_records_rel(&video_id))))
                .transpose()?,
            score_pairs: Vec::new(),
            on_pair,
            suppressed: 0,
        };
        pass.run(source.as_mut(), scanned.frames, &mut manifest)?;
        if let Some(sink) = pass.records.take() {
            sink.finish()?;
        }
        manifest.stats.agreement = pass
            .consistency
            .finish()
            .into_iter()
            .map(|c| c.map(|c| c.agreement))
            .collect();
        if let Some(rule) = &self.options.top_fraction {
            apply_top_fraction(
                rule,
                self.options.threshold,
                &pass.score_pairs,
                &mut pass.alternatives,
                &self.layout,
                &mut manifest,
            )?;
        }
        if pass.suppressed > 0 {
            manifest
                .warnings
                .push(format!("… and {} more warnings", pass.suppressed));
        }
        finish(&mut manifest);
        manifest.stats.timings_ms.total = ms(start);
        Ok(manifest)
    }

    /// Records pass 1 in the manifest and plans the pairs; `None` when the video ends here
    /// (failed, or no shot long enough).
    fn plan(
        &self,
        manifest: &mut VideoManifest,
        scanned: &VideoScan,
        video_seed: u64,
        shots_ms: f64,
    ) -> Option<Vec<FramePair>> {
        let stats = &mut manifest.stats;
        stats.timings_ms.shots = shots_ms;
        stats.frames_decoded = scanned.frames;
        (stats.width, stats.height) = (scanned.size.width, scanned.size.height);
        if let Some(e) = &scanned.stopped_by {
            let text = format!("pass 1: decoding stopped after {} frames: {e}", scanned.frames);
            manifest.warnings.push(text);
        }
        let why_not = match scanned.frames {
            0 => Some("no decodable video frame"),
            1 => Some("a single frame, so no frame pair"),
            _ => None,
        };
        if let Some(why) = why_not {
            let reason = format!("{}: {why}", manifest.input);
            manifest.mark_failed(reason);
            return None;
        }
        let stats = &mut manifest.stats;
        stats.shots = scanned
            .shots
            .iter()
            .map(|s| ShotRange {
                start: s.start,
                end: s.end,
            })
            .collect();
        let pairs = plan_pairs(&scanned.shots, &self.options.pairs, video_seed);
        stats.pairs_planned = pairs.len();
        stats.pairs = pairs.clone();
        if pairs.is_empty() {
            manifest.reason = Some(format!(
                "no shot is longer than the smallest pair gap ({} frames)",
                self.options.pairs.gap_min
            ));
            return None;
        }
        Some(pairs)
    }
}

/// Why a processed video gave no image, when it gave none.
fn finish(manifest: &mut VideoManifest) {
    manifest.images.sort_by_key(|r| r.frame);
    if !manifest.images.is_empty() {
        return;
    }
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

/// Pass 2 of one video.
struct VideoPass<'a> {
    miner: &'a Miner<'a>,
    context: PairContext<'a>,
    output: VideoOutput<'a>,
    window: FrameWindow,
    schedule: PairSchedule,
    best: BestPerFrame,
    /// Every reconstruction's agreement with the others of its frames (in score order).
    consistency: ConsistencyAccumulator,
    /// Where every reconstruction goes with `--save-records`.
    records: Option<RecordSink>,
    /// The pair behind each score (in the order of `stats.scores`).
    score_pairs: Vec<FramePair>,
    /// Per written frame, the records it would have from its other kept reconstructions, best
    /// score first, their annotations at their alternative paths (only under a fused rank).
    alternatives: HashMap<usize, Vec<ImageRecord>>,
    on_pair: &'a (dyn Fn(bool) + Sync),
    /// Warnings beyond [`MAX_WARNINGS`].
    suppressed: usize,
}

impl VideoPass<'_> {
    /// Decodes `source` in blocks of frames, and after each block reconstructs the pairs whose
    /// frames have all arrived and writes the frames no pending pair needs.
    fn run(
        &mut self,
        source: &mut dyn FrameSource,
        frames_in_pass1: usize,
        manifest: &mut VideoManifest,
    ) -> Result<(), MineError> {
        let block = self.miner.options.block_frames.max(1);
        let mut pending: Vec<Frame> = Vec::new();
        let (mut decoded, mut eof) = (0, false);
        let last_wanted = self.window.last_wanted();
        while !eof {
            let t = Instant::now();
            // Frames no pair uses are decoded (later frames depend on them) but not converted,
            // and nothing after the last used frame is decoded at all.
            let next = if last_wanted.is_none_or(|last| decoded > last) {
                Ok(None)
            } else if self.window.wants(decoded) {
                source.next_frame().map(|f| f.map(Some))
            } else {
                source.skip_frame().map(|more| more.then_some(None))
            };
            match next {
                Ok(Some(frame)) => {
                    decoded += 1;
                    pending.extend(frame);
                }
                Ok(None) => eof = true,
                Err(e) => {
                    eof = true;
                    // A break pass 1 saw too is reported once, by pass 1.
                    if decoded < frames_in_pass1 {
                        let text = format!("pass 2: decoding stopped after {decoded} of {frames_in_pass1} frames: {e}");
                        warn(manifest, &mut self.suppressed, text);
                    }
                }
            }
            manifest.stats.timings_ms.decode += ms(t);
            if pending.len() < block && !eof {
                continue;
            }
            self.extract(std::mem::take(&mut pending), manifest);
            let latest = if eof {
                usize::MAX
            } else {
                self.window.latest().unwrap_or(0)
            };
            self.reconstruct_ready(latest, manifest)?;
            self.write_done(latest, manifest)?;
        }
        Ok(())
    }

    /// SIFT on a block of frames, in parallel, and holds them.
    fn extract(&mut self, frames: Vec<Frame>, manifest: &mut VideoManifest) {
        // External records need the frames (to write them), not their features.
        let need_features = self.context.records.is_none();
        let options = self.miner.options;
        let input = self.output.input;
        type Extracted = (Frame, Option<Result<Features, FeatureError>>, f64);
        let extracted: Vec<Extracted> = frames
            .into_par_iter()
            .map(|frame| {
                let t = Instant::now();
                if !need_features {
                    return (frame, None, 0.0);
                }
                let (w, h) = (frame.size.width, frame.size.height);
                let features = GrayImage::from_rgb8_strided(w, h, &frame.rgb, 3 * w as usize, input)
                    .and_then(|g| extract_features(&g, &options.sift, options.backend));
                (frame, Some(features), ms(t))
            })
            .collect();
        for (frame, features, features_ms) in extracted {
            manifest.stats.timings_ms.features += features_ms;
            let features = match features {
                Some(Ok(f)) => Some(f),
                Some(Err(e)) => {
                    let text = format!("frame {}: SIFT failed: {e}", frame.index);
                    warn(manifest, &mut self.suppressed, text);
                    None
                }
                None => None,
            };
            manifest.stats.frames_with_features += usize::from(features.is_some());
            self.window.insert(HeldFrame {
                frame,
                features,
                features_ms,
            });
        }
    }

    /// Reconstructs (in parallel) every pair whose later frame is at most `latest`, scores the
    /// reconstructions in one batch and offers the kept ones to their frames.
    fn reconstruct_ready(&mut self, latest: usize, manifest: &mut VideoManifest) -> Result<(), MineError> {
        let ready: Vec<FramePair> = self.schedule.ready(latest).to_vec();
        let (window, context) = (&self.window, &self.context);
        let outcomes: Vec<PairOutcome> = ready
            .par_iter()
            .map(|&p| reconstruct_pair(p, window, context))
            .collect();
        let mut records: Vec<ReconstructionRecord> = Vec::new();
        let mut record_pairs: Vec<(FramePair, PairTimings, Option<Arc<PairGeometry>>)> = Vec::new();
        let stats = &mut manifest.stats;
        for (p, outcome) in ready.iter().zip(outcomes) {
            match outcome {
                PairOutcome::Rejected(why) => {
                    *stats.rejections.entry(why).or_insert(0) += 1;
                    (self.on_pair)(false);
                }
                PairOutcome::Reconstructed {
                    record,
                    timings,
                    geometry,
                } => {
                    stats.timings_ms.matching += timings.matching;
                    stats.timings_ms.two_view += timings.two_view;
                    records.push(*record);
                    record_pairs.push((*p, timings, geometry));
                }
            }
        }
        if records.is_empty() {
            return Ok(());
        }
        for r in &records {
            self.consistency.add(r);
            if let Some(sink) = &mut self.records {
                sink.write(r)?;
            }
        }
        let t = Instant::now();
        let scores = self.miner.scorer.score(&records);
        let scoring = ms(t);
        stats.timings_ms.scoring += scoring;
        let per_record = scoring / records.len() as f64;
        for ((record, (pair, mut timings, geometry)), score) in records.into_iter().zip(record_pairs).zip(scores) {
            stats.reconstructions += 1;
            stats.scores.push(score);
            self.score_pairs.push(pair);
            timings.scoring = per_record;
            let keep = self.miner.options.threshold.is_none_or(|tau| score >= tau);
            (self.on_pair)(keep);
            if keep {
                stats.kept += 1;
                self.best.offer(pair, record, score, timings, geometry);
            }
        }
        Ok(())
    }

    /// Releases the frames no pair after `latest` needs; writes those with a kept
    /// reconstruction (in parallel).
    fn write_done(&mut self, latest: usize, manifest: &mut VideoManifest) -> Result<(), MineError> {
        let finished: Vec<(HeldFrame, Candidate, Vec<Candidate>)> = self
            .window
            .release_done(latest)
            .into_iter()
            .filter_map(|h| {
                // No pair of this frame is still to come: compare its reconstructions now and
                // forget their depths (records from a file name their sequence otherwise, so
                // theirs wait for the video's end).
                self.consistency
                    .finish_frame(self.context.video_id, h.frame.index as u32);
                let others = self.best.take_others(h.frame.index);
                let chosen = self.best.take(h.frame.index)?;
                Some((h, chosen, others))
            })
            .collect();
        let t = Instant::now();
        let (output, options) = (&self.output, self.miner.options);
        type Written = (Option<ImageRecord>, Vec<ImageRecord>);
        let written: Vec<Result<Written, MineError>> = finished
            .par_iter()
            .map(|(held, chosen, others)| {
                let Some(image) = write_image(output, held, chosen, options)? else {
                    return Ok((None, Vec::new()));
                };
                let mut alternatives = Vec::new();
                for other in others {
                    alternatives.extend(write_alternative(output, held, other, options)?);
                }
                Ok((Some(image), alternatives))
            })
            .collect();
        manifest.stats.timings_ms.writing += ms(t);
        for w in written {
            let (image, alternatives) = w?;
            if let Some(r) = image {
                manifest.stats.images += 1;
                manifest.stats.point_pairs += r.num_pairs;
                if !alternatives.is_empty() {
                    self.alternatives.insert(r.frame, alternatives);
                }
                manifest.images.push(r);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
#[path = "video_job_tests.rs"]
mod tests;
