//! The relative keep rule (`MineOptions::top_fraction`) at a video's end. Frames are written
//! as soon as no pending pair needs them, before the video's (or shot's) scores are all known,
//! so every reconstruction that passes τ is offered to its frames and, once the video is done,
//! the images whose reconstruction is not in the top fraction of its group are deleted again.
//! With the best-score frame choice this equals choosing among the kept reconstructions only:
//! a frame's best score below the cutoff means all of its scores are. A fused rank
//! (`RankBy::ScoreAndAgreement`) is not monotone in the score, so there each written frame's
//! other kept reconstructions have their annotations waiting at alternative paths: a frame
//! whose best-scoring reconstruction falls below the cutoff takes the best-scoring one that
//! passes (its annotation renamed into place), and the frame goes only when none does.

use depthmine_dataset::manifest::{passes_keep_rule, ImageRecord, ShotRange, VideoManifest};
use depthmine_dataset::Layout;

use std::collections::HashMap;

use crate::error::MineError;
use crate::options::{RankBy, RankScope, TopFraction};
use crate::plan::FramePair;

/// The group (0-based) of a frame: 0 for the whole video, else the index of its shot.
fn group_of(scope: RankScope, shots: &[ShotRange], frame: usize) -> usize {
    match scope {
        RankScope::Video => 0,
        RankScope::Shot => shots
            .iter()
            .position(|s| (s.start..s.end).contains(&frame))
            .unwrap_or(shots.len()),
    }
}

fn remove_if_present(path: &std::path::Path, dir: bool) -> Result<(), MineError> {
    let result = if dir {
        std::fs::remove_dir_all(path)
    } else {
        std::fs::remove_file(path)
    };
    match result {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(MineError::io(path, e)),
        _ => Ok(()),
    }
}

/// Applies `rule` to a mined video: `score_pairs[i]` is the pair behind
/// `manifest.stats.scores[i]` (and `stats.agreement[i]`), `alternatives` the waiting records of
/// written frames' other reconstructions (best score first). Records each reconstruction's
/// cutoff (and, ranked by the fused key, its key), recounts the kept ones (`tau` still
/// applies), moves a frame whose reconstruction is below its group's cutoff to its best
/// alternative that passes, deletes the images (and their annotation and model) with none,
/// and removes every unused alternative.
pub(crate) fn apply_top_fraction(
    rule: &TopFraction,
    tau: Option<f64>,
    score_pairs: &[FramePair],
    alternatives: &mut HashMap<usize, Vec<ImageRecord>>,
    layout: &Layout,
    manifest: &mut VideoManifest,
) -> Result<(), MineError> {
    let stats = &mut manifest.stats;
    let groups: Vec<usize> = score_pairs
        .iter()
        .map(|p| group_of(rule.scope, &stats.shots, p.first))
        .collect();
    let keys = rule.keys(&stats.scores, &stats.agreement, &groups);
    let cutoffs = rule.cutoffs(&keys, &groups);
    stats.relative_cutoffs = groups.iter().map(|&g| cutoffs[g]).collect();
    if rule.by != RankBy::Score {
        stats.relative_keys = keys;
    }
    stats.kept = (0..stats.scores.len())
        .filter(|&i| stats.reconstruction_kept(i, tau))
        .count();
    // A reconstruction by its two frames, in either order (an image knows its frame and partner).
    let undirected = |a: usize, b: usize| (a.min(b), a.max(b));
    let index: HashMap<(usize, usize), usize> = score_pairs
        .iter()
        .enumerate()
        .map(|(i, p)| (undirected(p.first, p.second), i))
        .collect();
    let passes = |stats: &depthmine_dataset::manifest::VideoStats, r: &ImageRecord| {
        match index.get(&undirected(r.frame, r.paired_frame)) {
            Some(&i) => stats.reconstruction_kept(i, tau),
            // Every written image has its reconstruction among the scores; keep it if not.
            None => passes_keep_rule(r.score, tau, None),
        }
    };
    // Every alternative goes at the end: the ones moved into place are gone by then.
    let waiting: Vec<String> = alternatives
        .values()
        .flatten()
        .map(|r| r.annotation_path.clone())
        .collect();
    let mut kept_images = Vec::with_capacity(manifest.images.len());
    for image in std::mem::take(&mut manifest.images) {
        if passes(stats, &image) {
            kept_images.push(image);
            continue;
        }
        let others = alternatives.remove(&image.frame).unwrap_or_default();
        if let Some(pos) = others.iter().position(|r| passes(stats, r)) {
            let mut moved = others[pos].clone();
            let from = layout.path(&moved.annotation_path);
            let to = layout.path(&image.annotation_path);
            std::fs::rename(&from, &to).map_err(|e| MineError::io(&from, e))?;
            // A COLMAP model beside it would be the replaced reconstruction's.
            remove_if_present(
                &layout.path(&Layout::reconstruction_rel(&image.video_id, image.frame)),
                true,
            )?;
            moved.annotation_path = image.annotation_path.clone();
            stats.point_pairs = stats.point_pairs - image.num_pairs + moved.num_pairs;
            kept_images.push(moved);
            continue;
        }
        remove_if_present(&layout.path(&image.image_path), false)?;
        remove_if_present(&layout.path(&image.annotation_path), false)?;
        let model = Layout::reconstruction_rel(&image.video_id, image.frame);
        remove_if_present(&layout.path(&model), true)?;
        stats.images -= 1;
        stats.point_pairs -= image.num_pairs;
    }
    manifest.images = kept_images;
    alternatives.clear();
    for path in waiting {
        remove_if_present(&layout.path(&path), false)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use depthmine_dataset::manifest::PairTimings;

    fn image(layout: &Layout, frame: usize, paired_frame: usize, score: f64, alternative: bool) -> ImageRecord {
        let annotation_path = if alternative {
            Layout::annotation_alternative_rel("v", frame, paired_frame)
        } else {
            Layout::annotation_rel("v", frame)
        };
        let bytes = format!("{frame}-{paired_frame}");
        depthmine_dataset::write_atomically(&layout.path(&annotation_path), bytes.as_bytes()).expect("write");
        let image_path = Layout::image_rel("v", frame);
        if !alternative {
            depthmine_dataset::write_atomically(&layout.path(&image_path), b"jpeg").expect("write");
        }
        ImageRecord {
            image_path,
            annotation_path,
            video: "v.mp4".into(),
            video_id: "v".into(),
            frame,
            paired_frame,
            score,
            focal_px: 500.0,
            focal_observable: true,
            num_matches: 100,
            num_inliers: 90,
            num_pairs: 10 + paired_frame,
            width: 64,
            height: 48,
            timings_ms: PairTimings::default(),
            annotation_sha256: depthmine_dataset::sha256_hex(bytes.as_bytes()),
            depthmine_version: "test".into(),
            model_sha256: "m".into(),
        }
    }

    #[test]
    fn a_frame_whose_best_reconstruction_fails_a_fused_rule_takes_one_that_passes() {
        let root = std::env::temp_dir().join(format!("depthmine-relative-rule-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let layout = Layout::new(&root);
        // Reconstructions (0,4) score 5 / agreement 0.1, (0,8) 3 / 0.9, (4,8) 1 / 0.5: fused keys
        // 0.5, 0.75, 0.25, so the top third keeps (0,8) alone.
        let pair = |first, second| FramePair { first, second };
        let pairs = [pair(0, 4), pair(0, 8), pair(4, 8)];
        let mut manifest = VideoManifest::new("v.mp4".into(), "v".into());
        manifest.stats.shots = vec![ShotRange { start: 0, end: 100 }];
        manifest.stats.scores = vec![5.0, 3.0, 1.0];
        manifest.stats.agreement = vec![Some(0.1), Some(0.9), Some(0.5)];
        // Each frame was written from its best-scoring reconstruction; the others wait.
        manifest.images = vec![
            image(&layout, 0, 4, 5.0, false),
            image(&layout, 4, 0, 5.0, false),
            image(&layout, 8, 0, 3.0, false),
        ];
        manifest.stats.images = 3;
        manifest.stats.point_pairs = manifest.images.iter().map(|r| r.num_pairs).sum();
        let mut alternatives = HashMap::from([
            (0, vec![image(&layout, 0, 8, 3.0, true)]),
            (4, vec![image(&layout, 4, 8, 1.0, true)]),
            (8, vec![image(&layout, 8, 4, 1.0, true)]),
        ]);
        let rule = TopFraction {
            fraction: 1.0 / 3.0,
            scope: RankScope::Video,
            by: RankBy::ScoreAndAgreement,
        };
        apply_top_fraction(&rule, None, &pairs, &mut alternatives, &layout, &mut manifest).expect("rule");
        assert_eq!(manifest.stats.relative_keys, vec![0.5, 0.75, 0.25]);
        assert_eq!(manifest.stats.kept, 1);
        let kept: Vec<(usize, usize)> = manifest.images.iter().map(|r| (r.frame, r.paired_frame)).collect();
        assert_eq!(
            kept,
            vec![(0, 8), (8, 0)],
            "frame 0 moved to (0,8); frame 4 has nothing that passes"
        );
        assert_eq!(manifest.stats.images, 2);
        assert_eq!(manifest.stats.point_pairs, 18 + 10);
        let read = |rel: &str| std::fs::read_to_string(layout.path(rel)).ok();
        assert_eq!(
            read(&Layout::annotation_rel("v", 0)).as_deref(),
            Some("0-8"),
            "renamed into place"
        );
        assert_eq!(manifest.images[0].annotation_path, Layout::annotation_rel("v", 0));
        assert_eq!(read(&Layout::annotation_rel("v", 8)).as_deref(), Some("8-0"));
        assert!(read(&Layout::annotation_rel("v", 4)).is_none() && read(&Layout::image_rel("v", 4)).is_none());
        let left: Vec<_> = std::fs::read_dir(root.join("annotations").join("v"))
            .expect("annotations")
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .collect();
        assert_eq!(left.len(), 2, "no alternative left: {left:?}");
        assert!(alternatives.is_empty());
        let _ = std::fs::remove_dir_all(&root);
    }
}
