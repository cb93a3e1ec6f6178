//! Options of the miner, every field with its documented default.

use depthmine_features::{Backend, FlowOptions, MatchOptions, SiftOptions};
use depthmine_geometry::{DepthOrderRule, TwoViewOptions};
use depthmine_video::{ShotOptions, VideoOptions};

use crate::error::MineError;

/// How frame pairs are drawn within a shot (docs/architecture.md §6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairOptions {
    /// Temporal gap between the two frames, in frames. Default 8..=20 (0.27–0.67 s at 30 fps:
    /// enough baseline for parallax, little enough for overlap; on the mining GT clips QANet
    /// kept no pair of gap 4–5, docs/benchmarks.md).
    pub gap_min: usize,
    /// The largest gap (see `gap_min`).
    pub gap_max: usize,
    /// One pair per this many frames of a shot. Default 3.
    pub frames_per_pair: usize,
    /// At most this many pairs per shot. Default none: a shot's budget grows with its length,
    /// so a long single-shot video (a drive, a walk) gives as many pairs per second as a cut
    /// one (until 0.4.0 the default was 40, which a 10-minute shot got as a 1-minute one).
    pub max_pairs_per_shot: Option<usize>,
    /// A pair is reconstructed only with at least this many feature matches. Default 30.
    pub min_matches: usize,
    /// Pair frames lie on a grid of this stride (and gaps are multiples of it), so pairs share
    /// frames and SIFT runs on fewer of them. Default 4: with one pair per 3 frames, each frame
    /// SIFT'd is in ~2 pairs, so a frame is written when either reconstruction passes τ. Against
    /// the former plan (stride 1, one pair per 6 frames, gaps 4–20) it SIFTs 18–24 % fewer
    /// frames for as many kept images (docs/benchmarks.md).
    pub frame_stride: usize,
    /// A shot is planned in segments of this many frames, each once its frames have all
    /// arrived (`PairPlanner`), so the video is decoded once and only one segment's grid
    /// frames wait in memory (at 640×360 and stride 4, 75 frames: ~52 MB, and their SIFT
    /// features once the segment closes: peak RSS 256 MiB on a 720p clip, docs/benchmarks.md).
    /// A shot no longer than this gets exactly the pairs of a plan drawn with its whole
    /// length known. Default 300 (10 s at 30 fps; every clip the benchmarks and tests mine has
    /// shorter shots).
    pub segment_frames: usize,
}

impl Default for PairOptions {
    fn default() -> Self {
        Self {
            gap_min: 8,
            gap_max: 20,
            frames_per_pair: 3,
            max_pairs_per_shot: None,
            min_matches: 30,
            frame_stride: 4,
            segment_frames: 300,
        }
    }
}

/// The pre-screen before SIFT: a planned pair whose frames barely moved against each other is
/// dropped before either frame is SIFT'd (docs/architecture.md §6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrescreenOptions {
    /// Drop a pair when the `quantile` of its tracks' lengths (corners tracked both ways by
    /// [`depthmine_features::flow_below`]) is below this, pixels at 320 columns; 0 turns the
    /// screen off. It runs only when pairs are kept by τ alone ([`MineOptions::screens`]): with
    /// `--no-filter` or a relative rule a dropped pair would change what is written. Default 3:
    /// over 4 seeds of the mining GT clips, the bench clip and the real videos no pair τ kept
    /// is below 4.2 px, and below 3 px lie 13 % of the real videos' SIFT'd frames (20 % of
    /// bikes.mp4's; `bench/mine/prescreen.py`, docs/benchmarks.md).
    pub min_flow_px: f32,
    /// A pair is dropped only when at least this many corners were tracked both ways (fewer
    /// give no flow to trust: on hard pairs OpenCV's tracker and ours then disagree by tens
    /// of pixels, `bench/mine/flow.py`). Default 8.
    pub min_tracks: usize,
    /// Which quantile of the tracks' lengths is compared with `min_flow_px` (nearest rank).
    /// Default 0.8: "the camera barely moved" means most of the image barely moved. The median
    /// let go of kept pairs under forward motion, where the centre moves little (one pair of
    /// 360 kept on the synthetic GT clips, 4 seeds); the 80th percentile's kept minimum is 5.7
    /// px there and 4.2 px on the real videos (`bench/mine/prescreen.py --seeds 0,1,2,3`).
    pub quantile: f32,
    /// The tracker.
    pub flow: FlowOptions,
}

impl Default for PrescreenOptions {
    fn default() -> Self {
        Self {
            min_flow_px: 3.0,
            min_tracks: 8,
            quantile: 0.8,
            flow: FlowOptions::default(),
        }
    }
}

/// Relative-depth pairs per image (docs/architecture.md §6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeDepthOptions {
    /// At most this many point pairs per image. Default 300.
    pub max_pairs_per_image: usize,
    /// Skip point pairs whose depth ratio (farther / closer) is below this. Default 1.02.
    pub min_depth_ratio: f64,
    /// An image with fewer pairs than this is not written. Default 10.
    pub min_pairs_per_image: usize,
    /// Also skip a pair unless ln(z_far / z_near) exceeds this many standard deviations of the
    /// two depths' triangulation uncertainty, σ_z / z ≈ σ_px / (f · parallax) per point, so
    /// points seen with little parallax only form pairs with clearly different depths. Default
    /// 2; 0 disables it (the margin alone, as in the paper).
    pub uncertainty_sigmas: f64,
    /// Image-point noise σ_px of that uncertainty, pixels. Default 0.5.
    pub point_noise_px: f64,
}

impl Default for RelativeDepthOptions {
    fn default() -> Self {
        let rule = DepthOrderRule::default();
        Self {
            max_pairs_per_image: 300,
            min_depth_ratio: rule.min_depth_ratio,
            min_pairs_per_image: 10,
            uncertainty_sigmas: rule.uncertainty_sigmas,
            point_noise_px: rule.point_noise_px,
        }
    }
}

impl RelativeDepthOptions {
    /// Which point pairs have a depth order (the margin and the uncertainty test).
    pub fn order_rule(&self) -> DepthOrderRule {
        DepthOrderRule {
            min_depth_ratio: self.min_depth_ratio,
            uncertainty_sigmas: self.uncertainty_sigmas,
            point_noise_px: self.point_noise_px,
        }
    }
}

/// Which of a frame's kept reconstructions gives its relative-depth pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrameChoice {
    /// The highest QANet score (the default, with the filter).
    #[default]
    BestScore,
    /// The most reconstructed points, ties to the earlier pair: QANet plays no part, as for the
    /// unfiltered baselines (YT_UF, YT_Col); `--no-filter` uses it.
    MostPoints,
}

/// Where a relative keep rule ranks the scores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RankScope {
    /// All reconstructions of the video.
    #[default]
    Video,
    /// The reconstructions of each shot (a pair never spans a cut).
    Shot,
}

/// What a relative keep rule ranks reconstructions by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RankBy {
    /// QANet's score (the default).
    #[default]
    Score,
    /// The mean of the score's and the cross-reconstruction agreement's normalised ranks within
    /// the group ([`depthmine_qanet::fused_rank_keys`]; a reconstruction without a partner
    /// ranks by its score alone). Needs no GT; on the real RGB-D sets it orders GT quality
    /// better than the score, but its top 30 % was no better there (docs/benchmarks.md).
    ScoreAndAgreement,
}

/// A relative keep rule: a reconstruction is kept only when its score (or its fused rank,
/// [`RankBy`]) is among the top `fraction` of its video's (or shot's) reconstructions, ties
/// included. Real footage scores lower than the renders τ was chosen on (docs/benchmarks.md),
/// so an absolute τ keeps few of its images; a relative rule keeps a known share of every
/// video whatever its score scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TopFraction {
    /// In (0, 1]: the share of reconstructions kept, rounded up (at least one per group).
    pub fraction: f64,
    /// Per video or per shot.
    pub scope: RankScope,
    /// By the score alone or fused with the agreement.
    pub by: RankBy,
}

impl TopFraction {
    /// The value each reconstruction is ranked by: its score, or its fused rank key within its
    /// group (`agreements[i]`: reconstruction i's agreement, `None` without a partner).
    pub fn keys(&self, scores: &[f64], agreements: &[Option<f64>], groups: &[usize]) -> Vec<f64> {
        match self.by {
            RankBy::Score => scores.to_vec(),
            RankBy::ScoreAndAgreement => {
                let mut keys = vec![f64::NAN; scores.len()];
                let n_groups = groups.iter().max().map_or(0, |g| g + 1);
                let mut by_group: Vec<Vec<usize>> = vec![Vec::new(); n_groups];
                for (i, &g) in groups.iter().enumerate() {
                    by_group[g].push(i);
                }
                for members in by_group {
                    let s: Vec<f64> = members.iter().map(|&i| scores[i]).collect();
                    let a: Vec<Option<f64>> = members.iter().map(|&i| agreements.get(i).copied().flatten()).collect();
                    for (&i, k) in members.iter().zip(depthmine_qanet::fused_rank_keys(&s, &a)) {
                        keys[i] = k;
                    }
                }
                keys
            }
        }
    }

    /// The lowest kept score of each group: `scores` with `groups[i]` the group of `scores[i]`
    /// (groups numbered from 0). A group without scores gets `+∞` (keeps nothing).
    pub fn cutoffs(&self, scores: &[f64], groups: &[usize]) -> Vec<f64> {
        let n_groups = groups.iter().max().map_or(0, |g| g + 1);
        let mut by_group: Vec<Vec<f64>> = vec![Vec::new(); n_groups];
        for (&s, &g) in scores.iter().zip(groups) {
            by_group[g].push(s);
        }
        by_group
            .into_iter()
            .map(|mut v| {
                if v.is_empty() {
                    return f64::INFINITY;
                }
                v.sort_by(|a, b| b.total_cmp(a));
                // Less a hair before rounding up: 0.6 · 5 is 3.0000000000000004 in floating point.
                let k = ((self.fraction * v.len() as f64 - 1e-9).ceil() as usize).clamp(1, v.len());
                v[k - 1]
            })
            .collect()
    }
}

/// Everything [`crate::Miner`] needs besides the folder, the scorer and the reconstructor.
#[derive(Debug, Clone, PartialEq)]
pub struct MineOptions {
    /// Decoding: working size, frame limit, allowed containers.
    pub video: VideoOptions,
    /// Shot-cut detection.
    pub shots: ShotOptions,
    /// Which frame pairs are reconstructed.
    pub pairs: PairOptions,
    /// The pre-screen of planned pairs before SIFT.
    pub prescreen: PrescreenOptions,
    /// SIFT (the miner's default starts at octave 0: working frames are small already).
    pub sift: SiftOptions,
    /// Descriptor matching.
    pub matching: MatchOptions,
    /// The two-view engine (its seed is replaced per pair). Default
    /// [`TwoViewOptions::search_only`]: the shipped QANet and τ were trained on the focal
    /// search's cues, and with the (f, R, t) refinement the mining GT clips' unfiltered pairs
    /// agree less with GT (93.0 vs 94.3 %; low-texture clip 79 vs 87 %, docs/benchmarks.md).
    pub two_view: TwoViewOptions,
    /// The SIFT implementation.
    pub backend: Backend,
    /// Keep a reconstruction when its QANet score is ≥ this; `None` keeps all (YT_UF).
    /// Default [`MineOptions::DEFAULT_THRESHOLD`].
    pub threshold: Option<f64>,
    /// A relative keep rule applied besides τ (a reconstruction must pass both). Default `None`.
    pub top_fraction: Option<TopFraction>,
    /// Default [`FrameChoice::BestScore`].
    pub frame_choice: FrameChoice,
    /// Relative-depth pairs per image.
    pub relative: RelativeDepthOptions,
    /// JPEG quality of the written frames. Default 92.
    pub jpeg_quality: u8,
    /// Seed of the pair sampler, RANSAC and the point-pair sampler. Default 0.
    pub seed: u64,
    /// Frames decoded ahead of the pass, on a thread of their own, while the last segment's
    /// pairs are reconstructed (0: decode in line). Only when the miner's thread pool has more
    /// than one thread. The output is the same either way; memory grows by up to this many
    /// frames' pixels (a quarter of them, the grid frames, at the working size). Default
    /// [`MineOptions::DEFAULT_DECODE_AHEAD_FRAMES`].
    pub decode_ahead_frames: usize,
}

impl MineOptions {
    /// The default τ for the shipped model, chosen for high precision on a validation set of
    /// synthetic sequences passed through H.264 as its training renders were (seeds 3000–3029,
    /// CRF 28, used neither to train nor to test the model; `scripts/train-default-qanet.sh`):
    /// `depthmine qanet threshold --data VAL.jsonl --min-mean-quality 0.9` gives 5.610 (the
    /// reconstructions scoring ≥ τ, 22 % of all, have a mean GT quality of 0.90 against 0.65
    /// overall; 5.66 on the same scenes uncompressed). Retrained models need their own τ.
    pub const DEFAULT_THRESHOLD: f64 = 5.61;

    /// The default of [`MineOptions::decode_ahead_frames`]: a third of the pair plan's
    /// segment. A whole segment (300, the default until 2026-12-22) overlapped no more of a
    /// long video's decoding (10-minute 720p clip, 2 cores: 60–71 s wall either way, 78 s in
    /// line) but let peak memory grow with the video's length, as the decoder's lead at the
    /// pass's busiest moment varied: 250–260 MiB against 228–244 for the 1-minute clip
    /// (1.07× by medians), with 100 frames 224–227 against 216–218 (1.04×;
    /// `docs/benchmarks.md`).
    pub const DEFAULT_DECODE_AHEAD_FRAMES: usize = 100;

    /// The defaults with the SIFT implementation `backend`.
    pub fn new(backend: Backend) -> Self {
        Self {
            video: VideoOptions::default(),
            shots: ShotOptions::default(),
            pairs: PairOptions::default(),
            prescreen: PrescreenOptions::default(),
            // At the 640-px working size, no 2× upsampling: SIFT is 3.5× faster (19 vs 65 ms a
            // frame of bikes.mp4, one core) for 15 instead of 18 kept images.
            sift: SiftOptions {
                first_octave: 0,
                ..SiftOptions::default()
            },
            matching: MatchOptions::default(),
            two_view: TwoViewOptions::search_only(),
            backend,
            threshold: Some(Self::DEFAULT_THRESHOLD),
            top_fraction: None,
            frame_choice: FrameChoice::BestScore,
            relative: RelativeDepthOptions::default(),
            jpeg_quality: 92,
            seed: 0,
            decode_ahead_frames: Self::DEFAULT_DECODE_AHEAD_FRAMES,
        }
    }

    /// Whether the pre-screen runs: a positive `min_flow_px`, and pairs kept by τ alone (a
    /// pair τ would reject is not written then, so dropping it earlier changes nothing but
    /// the records of `--save-records`).
    pub fn screens(&self) -> bool {
        self.prescreen.min_flow_px > 0.0 && self.threshold.is_some() && self.top_fraction.is_none()
    }

    /// Checks that the options can work together.
    pub fn validate(&self) -> Result<(), MineError> {
        let p = &self.pairs;
        if p.gap_min == 0 || p.gap_max < p.gap_min {
            return Err(MineError::Options(format!(
                "pair gap {}..={} must satisfy 1 ≤ min ≤ max",
                p.gap_min, p.gap_max
            )));
        }
        if p.frame_stride == 0 || p.frame_stride > p.gap_max {
            return Err(MineError::Options(format!(
                "frame stride {} must be 1..=gap max ({})",
                p.frame_stride, p.gap_max
            )));
        }
        if p.frames_per_pair == 0 {
            return Err(MineError::Options("frames per pair must be ≥ 1".to_string()));
        }
        if p.max_pairs_per_shot == Some(0) {
            return Err(MineError::Options(
                "at most 0 pairs per shot would mine nothing".to_string(),
            ));
        }
        let r = &self.relative;
        if r.min_depth_ratio.is_nan() || r.min_depth_ratio < 1.0 {
            return Err(MineError::Options(format!(
                "depth-ratio margin {} must be ≥ 1",
                self.relative.min_depth_ratio
            )));
        }
        if self.threshold.is_some_and(|t| !t.is_finite()) {
            return Err(MineError::Options(
                "the threshold must be finite (or no filter)".to_string(),
            ));
        }
        if let Some(t) = &self.top_fraction {
            if !(t.fraction > 0.0 && t.fraction <= 1.0) {
                return Err(MineError::Options(format!(
                    "top fraction {} must be in (0, 1]",
                    t.fraction
                )));
            }
            // Images are written as their frames finish and pruned at the video's end, which
            // equals choosing among the kept reconstructions only when a frame takes its best score.
            if self.frame_choice != FrameChoice::BestScore {
                return Err(MineError::Options(
                    "a top-fraction rule needs the best-score frame choice".to_string(),
                ));
            }
        }
        if self.jpeg_quality == 0 || self.jpeg_quality > 100 {
            return Err(MineError::Options(format!(
                "JPEG quality {} outside 1..=100",
                self.jpeg_quality
            )));
        }
        if !(self.prescreen.min_flow_px >= 0.0 && self.prescreen.min_flow_px.is_finite()) {
            return Err(MineError::Options(format!(
                "pre-screen flow threshold {} must be ≥ 0 px",
                self.prescreen.min_flow_px
            )));
        }
        if !(0.0..=1.0).contains(&self.prescreen.quantile) {
            return Err(MineError::Options(format!(
                "pre-screen quantile {} must be in [0, 1]",
                self.prescreen.quantile
            )));
        }
        self.prescreen
            .flow
            .validate()
            .map_err(|e| MineError::Options(e.to_string()))?;
        self.sift.validate().map_err(|e| MineError::Options(e.to_string()))?;
        self.matching
            .validate()
            .map_err(|e| MineError::Options(e.to_string()))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn top_fraction_cutoffs_round_up_include_ties_and_keep_groups_apart() {
        let rule = |fraction| TopFraction {
            fraction,
            scope: RankScope::Shot,
            by: RankBy::Score,
        };
        let scores = [0.1, 3.0, 2.0, 2.0, -1.0, 5.0, 4.0];
        let groups = [0, 0, 0, 0, 0, 1, 1];
        // Group 0 sorted: 3, 2, 2, 0.1, -1: 40 % of 5 = 2 → the second score, 2.0 (a tie: both 2s
        // pass); group 1: 40 % of 2 = 0.8 → 1 score.
        assert_eq!(rule(0.4).cutoffs(&scores, &groups), vec![2.0, 5.0]);
        assert_eq!(rule(0.5).cutoffs(&scores, &groups), vec![2.0, 5.0]);
        // 60 % of 5 is exactly 3 (not 4, as 0.6 · 5 rounded up in floating point would give).
        assert_eq!(rule(0.6).cutoffs(&scores, &groups), vec![2.0, 4.0]);
        // 30 % of 5 = 1.5 → 2 scores; 30 % of 2 = 0.6 → 1 score.
        assert_eq!(rule(0.3).cutoffs(&scores, &groups), vec![2.0, 5.0]);
        assert_eq!(rule(1.0).cutoffs(&scores, &groups), vec![-1.0, 4.0]);
        // A tiny fraction still keeps the best of each group.
        assert_eq!(rule(1e-9).cutoffs(&scores, &groups), vec![3.0, 5.0]);
        // An empty group keeps nothing.
        assert_eq!(rule(0.5).cutoffs(&[1.0], &[1]), vec![f64::INFINITY, 1.0]);
    }

    #[test]
    fn a_top_fraction_outside_zero_to_one_or_with_most_points_is_refused() {
        let mut o = MineOptions::new(Backend::default_available().expect("a SIFT backend"));
        for fraction in [0.0, -0.5, 1.5, f64::NAN] {
            o.top_fraction = Some(TopFraction {
                fraction,
                scope: RankScope::Video,
                by: RankBy::Score,
            });
            assert!(o.validate().is_err(), "{fraction}");
        }
        o.top_fraction = Some(TopFraction {
            fraction: 0.3,
            scope: RankScope::Video,
            by: RankBy::Score,
        });
        assert!(o.validate().is_ok());
        o.frame_choice = FrameChoice::MostPoints;
        assert!(o.validate().is_err());
    }

    #[test]
    fn a_per_shot_cap_of_zero_is_refused_and_none_is_the_default() {
        let mut o = MineOptions::new(Backend::default_available().expect("a SIFT backend"));
        assert_eq!(o.pairs.max_pairs_per_shot, None);
        assert!(o.validate().is_ok());
        o.pairs.max_pairs_per_shot = Some(0);
        assert!(o.validate().is_err());
        o.pairs.max_pairs_per_shot = Some(1);
        assert!(o.validate().is_ok());
    }
}
