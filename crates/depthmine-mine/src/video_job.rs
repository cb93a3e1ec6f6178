//! One video through the miner, in one decoding pass: each frame feeds the shot detector and
//! the pair plan ([`PairPlanner`]), frames on the pair grid are held ([`FrameWindow`]), and
//! when the plan closes a segment (a cut, a long shot's segment full, the end) its pairs go
//! through the pre-screen (a pair the camera barely moved in is dropped before SIFT) → features
//! (SIFT once per frame, when a pair first needs it) → matches → two-view →
//! QANet → the choice per frame → relative depth, and the frames no later pair can use are
//! written and let go. Problems that do not stop the video (a stream that breaks part-way,
//! SIFT failing on a frame) are reported in the manifest's `warnings`.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use depthmine_dataset::manifest::{ImageRecord, PairTimings, ShotRange, VideoManifest};
use depthmine_dataset::{seed, Layout, PairRejection, ReconstructionRecord};
use depthmine_features::{extract_features, GrayImage};
use depthmine_qanet::{ConsistencyAccumulator, ConsistencyOptions};
use depthmine_video::{open_input, FrameSource, ShotDetector, VideoError};
use rayon::prelude::*;

use crate::error::MineError;
use crate::external::Reconstructor;
use crate::frame_choice::{BestPerFrame, Candidate};
use crate::frame_window::{FrameWindow, HeldFrame};
use crate::image_writer::{write_alternative, write_image, VideoOutput};
use crate::miner::Miner;
use crate::options::RankBy;
use crate::pair_job::{reconstruct_pair, PairContext, PairGeometry, PairOutcome};
use crate::plan::{FramePair, LaterUse, PairPlanner};
use crate::prescreen::screen_pairs;
use crate::record_sink::RecordSink;
use crate::relative_rule::apply_top_fraction;
use crate::scan::{scan_video, Scanned, Scanner};

/// Opens the frames of one input (once per video).
pub type OpenSource<'s> = &'s (dyn Fn() -> Result<Box<dyn FrameSource>, VideoError> + Sync);

/// At most this many warnings per manifest; the rest are counted.
const MAX_WARNINGS: usize = 20;

pub(crate) fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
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

    /// [`Miner::mine_video`] with the frames from `open` (called once) instead of the file:
    /// `input` names the video (its id and seed) but is not read.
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
            later: None,
            window: FrameWindow::new(),
            planned: Vec::new(),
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
            records: None,
            score_pairs: Vec::new(),
            on_pair,
            suppressed: 0,
        };
        let scanner = Scanner {
            detector: ShotDetector::new(self.options.shots),
            planner: PairPlanner::new(&self.options.pairs, video_seed),
            keep_previews: pass.screens(),
        };
        // Decoding runs ahead on its own thread only where another thread can reconstruct
        // meanwhile (`--jobs 1` stays one thread).
        let ahead = match rayon::current_num_threads() > 1 {
            true => self.options.decode_ahead_frames,
            false => 0,
        };
        let mut decoded = 0usize;
        let (scanner, result) = scan_video(scanner, open, ahead, &mut |step| {
            pass.step(step, &mut decoded, &mut manifest).transpose()
        });
        match result {
            Some(Ok(Ok(()))) => {}
            Some(Ok(Err(e))) => return Ok(manifest.failed(e.to_string())),
            Some(Err(e)) => return Err(e),
            // Every source ends with a step that gives a result; this is a decoder that stopped
            // without one.
            None => {
                let reason = format!("{}: decoding ended early", manifest.input);
                return Ok(manifest.failed(reason));
            }
        }
        manifest.stats.frames_decoded = decoded;
        if let Some(sink) = pass.records.take() {
            sink.finish()?;
        }
        let stats = &mut manifest.stats;
        stats.shots = scanner
            .into_shots()
            .iter()
            .map(|s| ShotRange {
                start: s.start,
                end: s.end,
            })
            .collect();
        stats.pairs_planned = pass.planned.len();
        stats.pairs = std::mem::take(&mut pass.planned);
        let why_not = match stats.frames_decoded {
            0 => Some("no decodable video frame"),
            1 => Some("a single frame, so no frame pair"),
            _ => None,
        };
        if let Some(why) = why_not {
            let reason = format!("{}: {why}", manifest.input);
            manifest.mark_failed(reason);
            manifest.stats.timings_ms.total = ms(start);
            return Ok(manifest);
        }
        if stats.pairs.is_empty() {
            manifest.reason = Some(format!(
                "no shot is longer than the smallest pair gap ({} frames)",
                self.options.pairs.gap_min
            ));
            manifest.stats.timings_ms.total = ms(start);
            return Ok(manifest);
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

/// The single pass over one video.
struct VideoPass<'a> {
    miner: &'a Miner<'a>,
    context: PairContext<'a>,
    output: VideoOutput<'a>,
    /// The plan as it stood after the last frame the pass took.
    later: Option<LaterUse>,
    window: FrameWindow,
    /// Every pair planned so far, in plan order (by second frame, then first).
    planned: Vec<FramePair>,
    best: BestPerFrame,
    /// Every reconstruction's agreement with the others of its frames (in score order).
    consistency: ConsistencyAccumulator,
    /// Where every reconstruction goes with `--save-records` (created with the first frame).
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
    /// Takes one step of decoding ([`scan_video`] gives them in order): holds a grid frame;
    /// whenever the plan closes a segment, reconstructs its pairs (their frames have all
    /// arrived) and writes the frames no later pair can use. `Ok(Some)` at the end:
    /// `Err(e)` inside when the video could not be opened or its first frame decoded (the
    /// video fails; nothing was written); `Err` on an output error.
    fn step(
        &mut self,
        step: Scanned,
        decoded: &mut usize,
        manifest: &mut VideoManifest,
    ) -> Result<Option<Result<(), VideoError>>, MineError> {
        let (closed, eof) = match step {
            Scanned::Opened(size) => {
                (manifest.stats.width, manifest.stats.height) = (size.width, size.height);
                return Ok(None);
            }
            Scanned::OpenFailed(e) => return Ok(Some(Err(e))),
            Scanned::Frame {
                held,
                closed,
                later,
                decode_ms,
                shots_ms,
            } => {
                self.later = Some(later);
                if *decoded == 0 {
                    self.start_output()?;
                }
                *decoded += 1;
                if let Some(frame) = held {
                    self.window.insert(frame);
                }
                let timings = &mut manifest.stats.timings_ms;
                timings.shots += shots_ms;
                timings.decode += decode_ms;
                (closed, false)
            }
            Scanned::End { error: Some(e), .. } if *decoded == 0 => return Ok(Some(Err(e))),
            Scanned::End { closed, error } => {
                if let Some(e) = error {
                    let text = format!("decoding stopped after {decoded} frames: {e}");
                    manifest.warnings.push(text);
                }
                (closed, true)
            }
        };
        if !closed.is_empty() {
            let ready = self.screen(&closed, manifest);
            self.extract(&ready, manifest);
            self.reconstruct(&ready, manifest)?;
            self.planned.extend(closed);
        }
        self.write_done(eof, manifest)?;
        Ok(eof.then_some(Ok(())))
    }

    /// The video gives frames: its earlier output goes, and its records file is started.
    fn start_output(&mut self) -> Result<(), MineError> {
        let layout = &self.miner.layout;
        layout.clear_video(self.context.video_id)?;
        if self.miner.save_records {
            self.records = Some(RecordSink::create(
                &layout.path(&Layout::qanet_records_rel(self.context.video_id)),
            )?);
        }
        Ok(())
    }

    /// Whether the pre-screen runs (records from a file need no SIFT to save).
    fn screens(&self) -> bool {
        self.miner.options.screens() && self.context.records.is_none()
    }

    /// The pairs of `closed` worth SIFT: all of them, or those the pre-screen lets through
    /// (the others are counted as rejected).
    fn screen(&mut self, closed: &[FramePair], manifest: &mut VideoManifest) -> Vec<FramePair> {
        if !self.screens() {
            return closed.to_vec();
        }
        let screened = screen_pairs(closed, &self.window, &self.miner.options.prescreen);
        let stats = &mut manifest.stats;
        stats.timings_ms.screen += screened.cpu_ms;
        for _ in &screened.dropped {
            *stats.rejections.entry(PairRejection::LittleMotion).or_insert(0) += 1;
            (self.on_pair)(false);
        }
        stats.screened_out.extend(screened.dropped);
        screened.kept
    }

    /// SIFT, in parallel, on the held frames that `pairs` use and that have no features yet.
    fn extract(&mut self, pairs: &[FramePair], manifest: &mut VideoManifest) {
        // External records need the frames (to write them), not their features.
        if self.context.records.is_some() {
            return;
        }
        let frames = self
            .window
            .take_unsifted(pairs.iter().flat_map(|p| [p.first, p.second]));
        let (options, input) = (self.miner.options, self.output.input);
        // Each frame with the error SIFT gave on it, if any.
        let extracted: Vec<(HeldFrame, Option<String>)> = frames
            .into_par_iter()
            .map(|mut held| {
                let t = Instant::now();
                let frame = &held.frame;
                let (w, h) = (frame.size.width, frame.size.height);
                let features = GrayImage::from_rgb8_strided(w, h, &frame.rgb, 3 * w as usize, input)
                    .and_then(|g| extract_features(&g, &options.sift, options.backend));
                held.features_ms = ms(t);
                held.sifted = true;
                match features {
                    Ok(f) => {
                        held.features = Some(f);
                        (held, None)
                    }
                    Err(e) => (held, Some(e.to_string())),
                }
            })
            .collect();
        for (held, error) in extracted {
            manifest.stats.timings_ms.features += held.features_ms;
            if let Some(e) = error {
                let text = format!("frame {}: SIFT failed: {e}", held.frame.index);
                warn(manifest, &mut self.suppressed, text);
            }
            manifest.stats.frames_with_features += usize::from(held.features.is_some());
            self.window.insert(held);
        }
    }

    /// Reconstructs `ready` (in parallel; their frames have all arrived), scores the
    /// reconstructions in one batch and offers the kept ones to their frames.
    fn reconstruct(&mut self, ready: &[FramePair], manifest: &mut VideoManifest) -> Result<(), MineError> {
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

    /// Releases the frames no later pair can use (all of them at the end of the video);
    /// writes those with a kept reconstruction (in parallel).
    fn write_done(&mut self, end: bool, manifest: &mut VideoManifest) -> Result<(), MineError> {
        let later = self.later;
        let done = self
            .window
            .release(|f| !end && later.is_some_and(|l| l.may_use_later(f)));
        let finished: Vec<(HeldFrame, Candidate, Vec<Candidate>)> = done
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
