//! The relative keep rule (`MineOptions::top_fraction`) at a video's end. Frames are written
//! as soon as no pending pair needs them, before the video's (or shot's) scores are all known,
//! so every reconstruction that passes τ is offered to its frames and, once the video is done,
//! the images whose reconstruction is not in the top fraction of its group are deleted again.
//! With the best-score frame choice this equals choosing among the kept reconstructions only:
//! a frame's best score below the cutoff means all of its scores are.

use depthmine_dataset::manifest::{passes_keep_rule, ShotRange, VideoManifest};
use depthmine_dataset::Layout;

use crate::error::MineError;
use crate::options::{RankScope, TopFraction};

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

/// Applies `rule` to a mined video: `score_frames[i]` is the first frame of the pair behind
/// `manifest.stats.scores[i]`. Records each reconstruction's cutoff, recounts the kept ones
/// (`tau` still applies) and deletes the images (and their annotation and model) below their
/// group's cutoff.
pub(crate) fn apply_top_fraction(
    rule: &TopFraction,
    tau: Option<f64>,
    score_frames: &[usize],
    layout: &Layout,
    manifest: &mut VideoManifest,
) -> Result<(), MineError> {
    let stats = &mut manifest.stats;
    let groups: Vec<usize> = score_frames
        .iter()
        .map(|&f| group_of(rule.scope, &stats.shots, f))
        .collect();
    let cutoffs = rule.cutoffs(&stats.scores, &groups);
    stats.relative_cutoffs = groups.iter().map(|&g| cutoffs[g]).collect();
    stats.kept = (0..stats.scores.len())
        .filter(|&i| stats.reconstruction_kept(i, tau))
        .count();
    let mut kept_images = Vec::with_capacity(manifest.images.len());
    for image in std::mem::take(&mut manifest.images) {
        let group = group_of(rule.scope, &stats.shots, image.frame);
        let cutoff = cutoffs.get(group).copied().unwrap_or(f64::INFINITY);
        if passes_keep_rule(image.score, tau, Some(cutoff)) {
            kept_images.push(image);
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
    Ok(())
}
