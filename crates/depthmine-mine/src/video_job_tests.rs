//! `Miner::mine_source` on synthetic frame sources: rendered scenes with known geometry, and
//! streams that break, so what the manifest reports can be checked against what happened.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use depthmine_dataset::manifest::{VideoManifest, VideoStatus};
use depthmine_dataset::{Layout, PairRejection};
use depthmine_features::Backend;
use depthmine_synth::{draw_scene, render_frame, Scenario};
use depthmine_video::{Frame, FrameSize, FrameSource, VideoError};

use crate::{MineOptions, Miner, RankBy, RankScope, Reconstructor, Scorer, TopFraction};

/// Frames from a list, failing with a decode error at `break_at` (if any).
struct ListSource {
    path: PathBuf,
    frames: Vec<Frame>,
    next: usize,
    break_at: Option<usize>,
}

impl FrameSource for ListSource {
    fn path(&self) -> &Path {
        &self.path
    }

    fn size(&self) -> FrameSize {
        self.frames[0].size
    }

    fn next_frame(&mut self) -> Result<Option<Frame>, VideoError> {
        if Some(self.next) == self.break_at {
            return Err(VideoError::Decode {
                path: self.path.clone(),
                frame: self.next,
                message: "synthetic break".into(),
            });
        }
        let f = self.frames.get(self.next).cloned();
        self.next += 1;
        Ok(f)
    }
}

/// `count` frames of a rendered handheld scene, 320×240.
fn rendered(count: usize) -> Vec<Frame> {
    let spec = draw_scene(11, Some(Scenario::General), (50.0, 70.0), &[]);
    (0..count)
        .map(|k| {
            let r = render_frame(&spec, k, 320, 240, 11);
            Frame {
                index: k,
                size: FrameSize {
                    width: 320,
                    height: 240,
                },
                rgb: r.rgb.iter().flatten().copied().collect(),
                time_s: None,
            }
        })
        .collect()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("depthmine-video-job-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

/// Mines `frames` with the shipped model, the stream breaking at frame `break_at`.
fn mine(name: &str, frames: &[Frame], break_at: Option<usize>) -> (VideoManifest, PathBuf) {
    let backend = Backend::default_available().expect("a SIFT backend");
    mine_with(name, name, frames, break_at, &MineOptions::new(backend))
}

/// [`mine`] into folder `name` with other options, the input named `clip`.mp4 (its name seeds the video).
fn mine_with(
    name: &str,
    clip: &str,
    frames: &[Frame],
    break_at: Option<usize>,
    options: &MineOptions,
) -> (VideoManifest, PathBuf) {
    let out = scratch(name);
    let device = depthmine_qanet::default_device(false);
    let scorer = Scorer::new(depthmine_qanet::shipped_model(&device).expect("shipped model"), device);
    let reconstructor = Reconstructor::TwoView;
    let miner = Miner::new(Layout::new(&out), options, &scorer, &reconstructor);
    let opens = AtomicUsize::new(0);
    let input = out.join(format!("{clip}.mp4"));
    let open = || -> Result<Box<dyn FrameSource>, VideoError> {
        opens.fetch_add(1, Ordering::SeqCst);
        Ok(Box::new(ListSource {
            path: input.clone(),
            frames: frames.to_vec(),
            next: 0,
            break_at,
        }))
    };
    let manifest = miner.mine_source(&input, &open, &|_| {}).expect("mines");
    assert_eq!(opens.load(Ordering::SeqCst), 1, "one pass: the input is opened once");
    (manifest, out)
}

#[test]
fn a_rendered_scene_gives_images_whose_files_exist() {
    let frames = rendered(36);
    let (m, out) = mine("rendered", &frames, None);
    assert_eq!(m.status, VideoStatus::Done, "{:?}", m.reason);
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    assert_eq!(m.stats.frames_decoded, 36);
    assert!(
        m.stats.pairs_planned > 0 && m.stats.reconstructions > 0,
        "{:?}",
        m.stats
    );
    assert!(
        m.stats.images > 0,
        "a textured handheld scene keeps images: {:?}",
        m.stats
    );
    let pairs_accounted: usize = m.stats.rejections.values().sum::<usize>() + m.stats.reconstructions;
    assert_eq!(
        pairs_accounted, m.stats.pairs_planned,
        "every planned pair is rejected or reconstructed"
    );
    // One agreement per reconstruction, in score order; a rendered rigid scene agrees with
    // itself wherever two reconstructions share a frame.
    assert_eq!(m.stats.agreement.len(), m.stats.scores.len());
    let compared: Vec<f64> = m.stats.agreement.iter().flatten().copied().collect();
    assert!(
        compared.iter().all(|a| (0.0..=1.0).contains(a)),
        "{:?}",
        m.stats.agreement
    );
    assert!(!compared.is_empty(), "some reconstructions share a frame");
    assert!(
        compared.iter().sum::<f64>() / compared.len() as f64 > 0.8,
        "{compared:?}"
    );
    for r in &m.images {
        assert!(out.join(&r.image_path).is_file() && out.join(&r.annotation_path).is_file());
        assert!(r.frame < 36 && r.paired_frame < 36 && r.frame != r.paired_frame);
    }
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_stream_that_breaks_is_reported_once_and_mined_up_to_the_break() {
    let frames = rendered(30);
    let (m, out) = mine("break", &frames, Some(20));
    assert_eq!(m.status, VideoStatus::Done);
    assert_eq!(m.stats.frames_decoded, 20);
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    assert!(
        m.warnings[0].contains("decoding stopped after 20 frames") && m.warnings[0].contains("synthetic break"),
        "{:?}",
        m.warnings
    );
    assert!(!m.stats.pairs.is_empty() && m.stats.pairs.iter().all(|p| p.second < 20));
    // Pairs are planned as frames arrive, so none waits for a frame that never came.
    assert_eq!(m.stats.rejections.get(&PairRejection::FrameUnavailable), None);
    assert!(m.images.iter().all(|r| r.frame < 20 && r.paired_frame < 20));
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn the_plan_follows_the_shots_found_in_the_same_pass_and_long_shots_go_in_segments() {
    // Two shots back to back, a cut at 40: the second is the scene again, much darker.
    let mut frames = rendered(40);
    for k in 0..40 {
        let f = &frames[k];
        frames.push(Frame {
            index: 40 + k,
            rgb: f.rgb.iter().map(|v| v / 4).collect(),
            ..f.clone()
        });
    }
    let backend = Backend::default_available().expect("a SIFT backend");
    let mut options = MineOptions::new(backend);
    options.threshold = None;
    let (m, out) = mine_with("shots", "clip", &frames, None, &options);
    let shots: Vec<(usize, usize)> = m.stats.shots.iter().map(|s| (s.start, s.end)).collect();
    assert_eq!(shots, vec![(0, 40), (40, 80)]);
    let as_shots: Vec<depthmine_video::Shot> = shots
        .iter()
        .map(|&(start, end)| depthmine_video::Shot { start, end })
        .collect();
    let video_seed = depthmine_dataset::seed::video_seed(options.seed, "clip.mp4");
    assert_eq!(
        m.stats.pairs,
        crate::plan_pairs(&as_shots, &options.pairs, video_seed),
        "the pass plans what the shots it found give"
    );
    assert!(m.stats.pairs.iter().all(|p| p.first >= 40 || p.second < 40));
    assert!(m.stats.images > 0);
    // A shot split in segments (here of 20 frames) is mined segment by segment: pairs end
    // in the segment that drew them and reach back at most a gap.
    let mut short = options.clone();
    short.pairs.segment_frames = 20;
    let (m1, out1) = mine_with("shots-20", "clip", &frames, None, &short);
    assert_eq!(m1.stats.pairs, crate::plan_pairs(&as_shots, &short.pairs, video_seed));
    assert_ne!(m1.stats.pairs, m.stats.pairs);
    assert!(
        m1.stats.images > 0
            && m1.stats.reconstructions + m1.stats.rejections.values().sum::<usize>() == m1.stats.pairs_planned
    );
    let _ = std::fs::remove_dir_all(out);
    let _ = std::fs::remove_dir_all(out1);
}

#[test]
fn frames_sift_cannot_use_are_warned_about_and_a_broken_first_frame_fails_the_video() {
    // 12×12 frames are below SIFT's minimum size; 300 of them plan 100 pairs on 75 frames.
    let tiny: Vec<Frame> = (0..300)
        .map(|k| Frame {
            index: k,
            size: FrameSize { width: 12, height: 12 },
            rgb: vec![128; 12 * 12 * 3],
            time_s: None,
        })
        .collect();
    let (m, out) = mine("tiny", &tiny, None);
    assert_eq!(m.stats.frames_with_features, 0);
    assert!(m.warnings.iter().any(|w| w.contains("SIFT failed")), "{:?}", m.warnings);
    assert!(m.warnings.len() <= super::MAX_WARNINGS + 1);
    assert!(
        m.warnings.last().is_some_and(|w| w.contains("more warnings")),
        "{:?}",
        m.warnings
    );
    assert_eq!(
        m.stats.rejections.get(&PairRejection::FeaturesFailed),
        Some(&m.stats.pairs_planned)
    );
    let _ = std::fs::remove_dir_all(out);
    let (m, out) = mine("first", &tiny, Some(0));
    assert_eq!(m.status, VideoStatus::Failed);
    assert!(
        m.reason.as_deref().is_some_and(|r| r.contains("synthetic break")),
        "{:?}",
        m.reason
    );
    let _ = std::fs::remove_dir_all(out);
}

/// The same rendered clip mined with every reconstruction kept and under a top-fraction rule:
/// (unfiltered manifest, its folder), (the rule's manifest, its folder).
fn mine_unfiltered_and_top(
    name: &str,
    fraction: f64,
    by: RankBy,
) -> ((VideoManifest, PathBuf), (VideoManifest, PathBuf)) {
    let frames = rendered(48);
    let backend = Backend::default_available().expect("a SIFT backend");
    let mut all = MineOptions::new(backend);
    all.threshold = None;
    let every = mine_with(&format!("{name}-all"), "clip", &frames, None, &all);
    let mut top = all.clone();
    top.top_fraction = Some(TopFraction {
        fraction,
        scope: RankScope::Video,
        by,
    });
    (every, mine_with(&format!("{name}-top"), "clip", &frames, None, &top))
}

#[test]
fn a_top_fraction_keeps_exactly_the_images_of_the_best_reconstructions() {
    let ((every, every_out), (m, out)) = mine_unfiltered_and_top("top-40", 0.4, RankBy::Score);
    assert_eq!(m.stats.scores, every.stats.scores, "the rule changes no score");
    assert_eq!(m.stats.relative_cutoffs.len(), m.stats.scores.len());
    let n = m.stats.scores.len();
    assert!(n >= 5, "enough reconstructions to rank: {n}");
    let cutoff = m.stats.relative_cutoffs[0];
    assert!(
        m.stats.relative_cutoffs.iter().all(|&c| c == cutoff),
        "one group per video"
    );
    let above = m.stats.scores.iter().filter(|&&s| s >= cutoff).count();
    assert_eq!(m.stats.kept, above);
    assert!(above >= (0.4 * n as f64).ceil() as usize && above < n, "{above} of {n}");
    // The kept images are the unfiltered run's images whose score reaches the cutoff, byte for
    // byte; the others are gone from the folder.
    let expected: Vec<_> = every.images.iter().filter(|r| r.score >= cutoff).collect();
    assert!(!expected.is_empty() && expected.len() < every.images.len());
    assert_eq!(m.images.len(), expected.len());
    assert_eq!(m.stats.images, m.images.len());
    assert_eq!(m.stats.point_pairs, m.images.iter().map(|r| r.num_pairs).sum::<usize>());
    for (r, e) in m.images.iter().zip(&expected) {
        assert_eq!(
            (r.frame, r.annotation_sha256.as_str()),
            (e.frame, e.annotation_sha256.as_str())
        );
        // (The video id names the input's folder, so the two runs' paths differ.)
        let read = |path: PathBuf| std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(read(out.join(&r.image_path)), read(every_out.join(&e.image_path)));
    }
    let video_id = &m.images[0].video_id;
    for r in every.images.iter().filter(|r| r.score < cutoff) {
        let image = out.join(Layout::image_rel(video_id, r.frame));
        let annotation = out.join(Layout::annotation_rel(video_id, r.frame));
        assert!(
            !image.exists() && !annotation.exists(),
            "{} was not removed",
            image.display()
        );
    }
    let _ = std::fs::remove_dir_all(out);
    let _ = std::fs::remove_dir_all(every_out);
}

#[test]
fn a_fused_top_fraction_ranks_by_score_and_agreement_and_keeps_those_images() {
    let ((every, every_out), (m, out)) = mine_unfiltered_and_top("fused-50", 0.5, RankBy::ScoreAndAgreement);
    let n = m.stats.scores.len();
    assert!(n >= 5, "enough reconstructions to rank: {n}");
    assert_eq!(m.stats.scores, every.stats.scores, "the rule changes no score");
    assert_eq!(m.stats.agreement, every.stats.agreement);
    assert!(
        m.stats.agreement.iter().filter(|a| a.is_some()).count() * 2 > n,
        "the default plan shares frames: most reconstructions have a partner"
    );
    // The keys are the fused ranks of the whole video (one group).
    let keys = depthmine_qanet::fused_rank_keys(&m.stats.scores, &m.stats.agreement);
    assert_eq!(m.stats.relative_keys, keys);
    let cutoff = m.stats.relative_cutoffs[0];
    let kept: Vec<usize> = (0..n).filter(|&i| keys[i] >= cutoff).collect();
    assert_eq!(m.stats.kept, kept.len());
    assert!(kept.len() >= n.div_ceil(2) && kept.len() < n, "{} of {n}", kept.len());
    // Every written image's reconstruction passes; a frame whose best-scoring reconstruction
    // fails took a lower-scoring one that passes (or went). Scores are distinct floats here, so a
    // score names its reconstruction.
    let index_of = |score: f64| {
        m.stats
            .scores
            .iter()
            .position(|&s| s == score)
            .expect("a scored reconstruction")
    };
    let mut switched = 0;
    for r in &m.images {
        assert!(keys[index_of(r.score)] >= cutoff, "frame {}", r.frame);
        let e = every
            .images
            .iter()
            .find(|e| e.frame == r.frame)
            .expect("in the unfiltered run");
        if e.paired_frame == r.paired_frame {
            assert_eq!(r.annotation_sha256, e.annotation_sha256, "frame {}", r.frame);
        } else {
            switched += 1;
            assert!(
                keys[index_of(e.score)] < cutoff && r.score < e.score,
                "frame {}",
                r.frame
            );
        }
        let npy = std::fs::read(out.join(&r.annotation_path)).expect("annotation");
        assert_eq!(depthmine_dataset::sha256_hex(&npy), r.annotation_sha256);
    }
    for e in &every.images {
        if keys[index_of(e.score)] >= cutoff {
            assert!(m.images.iter().any(|r| r.frame == e.frame), "frame {} passes", e.frame);
        }
    }
    let video_id = &m.images[0].video_id;
    let left: Vec<_> = std::fs::read_dir(out.join("annotations").join(video_id))
        .expect("annotations")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.contains(".alt-"))
        .collect();
    assert!(left.is_empty(), "alternatives left behind: {left:?}");
    assert_eq!(m.stats.point_pairs, m.images.iter().map(|r| r.num_pairs).sum::<usize>());
    eprintln!("{switched} of {} images took another reconstruction", m.images.len());
    assert!(!m.images.is_empty() && m.images.len() < every.images.len());
    let _ = std::fs::remove_dir_all(out);
    let _ = std::fs::remove_dir_all(every_out);
}

#[test]
fn a_static_camera_is_screened_out_before_sift_unless_every_reconstruction_is_kept() {
    // One rendered frame shown 36 times: the camera never moves.
    let still: Vec<Frame> = (0..36)
        .map(|k| Frame {
            index: k,
            ..rendered(1).remove(0)
        })
        .collect();
    let (m, _) = mine("still", &still, None);
    assert_eq!(m.status, VideoStatus::Done, "{:?}", m.reason);
    let planned = m.stats.pairs_planned;
    assert!(planned > 0);
    assert_eq!(m.stats.rejections.get(&PairRejection::LittleMotion), Some(&planned));
    assert_eq!(m.stats.screened_out.len(), planned);
    assert!(
        m.stats.screened_out.iter().all(|p| p.flow_px < 0.1),
        "{:?}",
        m.stats.screened_out
    );
    // No frame was SIFT'd and nothing reconstructed; the reason says why.
    assert_eq!(
        (m.stats.frames_with_features, m.stats.reconstructions, m.stats.images),
        (0, 0, 0)
    );
    assert!(
        m.reason.as_deref().is_some_and(|r| r.contains("little_motion")),
        "{:?}",
        m.reason
    );
    assert!(m.stats.timings_ms.screen > 0.0);

    // Without the filter every reconstruction would be written, so nothing is screened.
    let backend = Backend::default_available().expect("a SIFT backend");
    let unfiltered = MineOptions {
        threshold: None,
        ..MineOptions::new(backend)
    };
    let (m, _) = mine_with("still-unfiltered", "still", &still, None, &unfiltered);
    assert!(m.stats.screened_out.is_empty() && !m.stats.rejections.contains_key(&PairRejection::LittleMotion));
    assert!(m.stats.frames_with_features > 0, "{:?}", m.stats);
}

/// Decoding ahead on its own thread (here at most 2 frames ahead, so it waits on the pass
/// all along) gives the pass the same frames and segments in the same order: the same
/// pairs, scores, warnings and bytes as decoding in line, on a whole stream and on one that
/// breaks.
#[test]
fn decoding_ahead_on_a_thread_mines_exactly_what_decoding_in_line_does() {
    let frames = rendered(44);
    let backend = Backend::default_available().expect("a SIFT backend");
    let mut options = MineOptions::new(backend);
    // Segments of 20 frames: the pass reconstructs while later frames are being decoded.
    options.pairs.segment_frames = 20;
    let pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool")
    };
    for break_at in [None, Some(33)] {
        let mut runs = Vec::new();
        for (name, threads, ahead) in [("inline", 1, 300), ("ahead", 2, 2)] {
            options.decode_ahead_frames = ahead;
            let name = format!("ahead-{name}-{}", break_at.unwrap_or(0));
            let (m, out) = pool(threads).install(|| mine_with(&name, "ahead", &frames, break_at, &options));
            let files: Vec<(String, Vec<u8>)> = m
                .images
                .iter()
                .flat_map(|r| [&r.image_path, &r.annotation_path])
                .map(|p| {
                    // The folder is named by the input's path, which differs between the runs.
                    let name = Path::new(p).file_name().expect("a file").to_string_lossy().into_owned();
                    (name, std::fs::read(out.join(p)).expect("written file"))
                })
                .collect();
            let _ = std::fs::remove_dir_all(&out);
            runs.push((m, files));
        }
        let ((a, files_a), (b, files_b)) = (&runs[0], &runs[1]);
        assert!(!a.images.is_empty(), "{:?}", a.stats);
        assert_eq!(a.stats.frames_decoded, b.stats.frames_decoded);
        assert_eq!(a.stats.pairs, b.stats.pairs);
        assert_eq!(a.stats.scores, b.stats.scores);
        assert_eq!(a.stats.rejections, b.stats.rejections);
        assert_eq!(a.stats.shots.len(), b.stats.shots.len());
        // The warnings name the input, whose folder differs between the runs.
        let unnamed =
            |m: &VideoManifest| -> Vec<String> { m.warnings.iter().map(|w| w.replace(&m.input, "INPUT")).collect() };
        assert_eq!(unnamed(a), unnamed(b));
        assert_eq!(a.warnings.len(), usize::from(break_at.is_some()), "{:?}", a.warnings);
        assert_eq!(files_a, files_b, "images and annotations, byte for byte");
    }
}
