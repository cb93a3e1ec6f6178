//! Frame pairs to reconstruct, planned while the frames arrive, so one decoding pass both
//! finds the shots and mines them (docs/architecture.md §6). Within each shot pair frames lie
//! on a grid of the stride from the shot's first frame, gaps are multiples of the stride in
//! range, and each shot (or each segment of a long one) draws its pairs, seeded, once its
//! frames have all arrived.

use depthmine_video::Shot;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::options::PairOptions;

pub use depthmine_dataset::manifest::FramePair;

/// What the plan says as one frame arrives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlannedFrame {
    /// Whether the frame is on its shot's grid, so a pair may use it: it must be held until
    /// [`PairPlanner::may_use_later`] says otherwise.
    pub on_grid: bool,
    /// The pairs of the segment that this frame closed (a cut, or a long shot's segment
    /// full), sorted by (second, first): all their frames came before this one.
    pub pairs: Vec<FramePair>,
}

/// Which held frames a later pair may still use, as the plan stood after one frame
/// ([`PairPlanner::later_use`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LaterUse {
    shot_start: Option<usize>,
    segment_start: usize,
    gap_max: usize,
    stride: usize,
    cap_left: bool,
}

impl LaterUse {
    /// Whether a pair planned after this point may use frame `index`.
    pub fn may_use_later(&self, index: usize) -> bool {
        let Some(shot_start) = self.shot_start else {
            return false;
        };
        // Later pairs end in the open segment or after it, and start within the shot and at
        // most the largest gap before their end.
        index >= shot_start
            && index + self.gap_max >= self.segment_start
            && (index - shot_start).is_multiple_of(self.stride)
            && self.cap_left
    }
}

/// The pair plan of one video, fed every frame in order with whether a shot starts there
/// ([`depthmine_video::ShotDetector::push`] says so as the frame arrives), then
/// [`PairPlanner::finish`]ed.
///
/// A shot is planned in segments of `segment_frames` frames, each once it is complete (or
/// the shot ends). A segment draws ⌈its frames/`frames_per_pair`⌉ distinct pairs (at most
/// what `max_pairs_per_shot` leaves), each a gap uniform over the multiples of the stride in
/// range and then a position uniform among those where the pair fits: for a shot's first
/// segment both frames within it, for a later one the second frame within it and the first up
/// to a gap earlier. So a shot no longer than a segment gets exactly the pairs that drawing
/// with the whole video decoded first gave (until 0.5.0's single pass), and a long shot as
/// many pairs per frame all along, while only one segment's grid frames wait in memory.
pub struct PairPlanner {
    options: PairOptions,
    seed: u64,
    next_index: usize,
    /// The current shot's first frame (`None` before the first frame).
    shot_start: Option<usize>,
    /// The current segment's first frame.
    segment_start: usize,
    /// Pairs planned in the current shot.
    planned: usize,
}

impl PairPlanner {
    /// A plan with `options`, seeded by `seed` (the video's seed).
    pub fn new(options: &PairOptions, seed: u64) -> Self {
        Self {
            options: *options,
            seed,
            next_index: 0,
            shot_start: None,
            segment_start: 0,
            planned: 0,
        }
    }

    fn stride(&self) -> usize {
        self.options.frame_stride.max(1)
    }

    /// Frames per segment: a multiple of the stride (so every segment starts on the grid) and
    /// at least the largest gap (so a later segment's pairs start within the shot).
    fn segment_frames(&self) -> usize {
        let stride = self.stride();
        self.options
            .segment_frames
            .max(self.options.gap_max)
            .max(1)
            .div_ceil(stride)
            * stride
    }

    /// The next frame (0, 1, 2, …) arrives; `new_shot`: a shot starts at it (the first frame
    /// always starts one).
    pub fn push(&mut self, new_shot: bool) -> PlannedFrame {
        let index = self.next_index;
        self.next_index += 1;
        let mut pairs = Vec::new();
        match self.shot_start {
            None => self.start_shot(index),
            Some(_) if new_shot => {
                pairs = self.close_segment(index);
                self.start_shot(index);
            }
            Some(_) if index - self.segment_start >= self.segment_frames() => {
                pairs = self.close_segment(index);
                self.segment_start = index;
            }
            Some(_) => {}
        }
        let shot_start = self.shot_start.unwrap_or(index);
        PlannedFrame {
            on_grid: (index - shot_start).is_multiple_of(self.stride()),
            pairs,
        }
    }

    /// The end of the video: the pairs of its last segment.
    pub fn finish(&mut self) -> Vec<FramePair> {
        let pairs = self.close_segment(self.next_index);
        self.segment_start = self.next_index;
        pairs
    }

    /// Whether a pair planned after the frames pushed so far may still use frame `index`
    /// (a held frame for which it is false can be let go, its pairs all planned).
    pub fn may_use_later(&self, index: usize) -> bool {
        self.later_use().may_use_later(index)
    }

    /// The plan as it stands, for [`LaterUse::may_use_later`] (a copy: a pass that runs
    /// behind decoding asks the plan as it was at its own frame).
    pub fn later_use(&self) -> LaterUse {
        LaterUse {
            shot_start: self.shot_start,
            segment_start: self.segment_start,
            gap_max: self.options.gap_max,
            stride: self.stride(),
            cap_left: self.options.max_pairs_per_shot.is_none_or(|cap| self.planned < cap),
        }
    }

    fn start_shot(&mut self, index: usize) {
        self.shot_start = Some(index);
        self.segment_start = index;
        self.planned = 0;
    }

    /// The pairs ending in frames `segment_start..end` of the current shot.
    fn close_segment(&mut self, end: usize) -> Vec<FramePair> {
        let (Some(shot_start), start) = (self.shot_start, self.segment_start) else {
            return Vec::new();
        };
        let o = &self.options;
        let len = end - start;
        let first_segment = start == shot_start;
        if len == 0 || (first_segment && len <= o.gap_min) {
            return Vec::new();
        }
        let budget = len.div_ceil(o.frames_per_pair.max(1)).min(
            o.max_pairs_per_shot
                .map_or(usize::MAX, |cap| cap.saturating_sub(self.planned)),
        );
        let stride = self.stride();
        // Gaps are multiples of the stride within [gap_min, gap_max], and fit in a first segment.
        let max_gap = if first_segment {
            o.gap_max.min(len - 1)
        } else {
            o.gap_max
        };
        let (min_mult, max_mult) = (o.gap_min.div_ceil(stride), max_gap / stride);
        if max_mult < min_mult || budget == 0 {
            return Vec::new();
        }
        let mut rng = ChaCha8Rng::seed_from_u64(depthmine_dataset::seed::shot_seed(self.seed, start));
        let mut chosen: Vec<FramePair> = Vec::with_capacity(budget);
        let mut attempts = 0;
        while chosen.len() < budget && attempts < 20 * budget {
            attempts += 1;
            let gap = stride * rng.random_range(min_mult..=max_mult);
            let pair = if first_segment {
                let first = start + stride * rng.random_range(0..=(len - 1 - gap) / stride);
                FramePair {
                    first,
                    second: first + gap,
                }
            } else {
                let second = start + stride * rng.random_range(0..=(len - 1) / stride);
                FramePair {
                    first: second - gap,
                    second,
                }
            };
            if !chosen.contains(&pair) {
                chosen.push(pair);
            }
        }
        self.planned += chosen.len();
        chosen.sort_by_key(|p| (p.second, p.first));
        chosen
    }
}

/// The pairs of all `shots` (consecutive, from frame 0), sorted by (second, first): what
/// [`PairPlanner`] plans for them as their frames arrive.
pub fn plan_pairs(shots: &[Shot], options: &PairOptions, seed: u64) -> Vec<FramePair> {
    let mut planner = PairPlanner::new(options, seed);
    let mut pairs = Vec::new();
    for shot in shots {
        for index in shot.start..shot.end {
            pairs.extend(planner.push(index == shot.start).pairs);
        }
    }
    pairs.extend(planner.finish());
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plan of 0.4.0, which drew each shot's pairs after a first pass had found the
    /// shots: the reference a shot no longer than a segment must match exactly.
    fn whole_shot_plan(shots: &[Shot], options: &PairOptions, seed: u64) -> Vec<FramePair> {
        let mut pairs = Vec::new();
        for shot in shots {
            if shot.len() <= options.gap_min {
                continue;
            }
            let budget = shot
                .len()
                .div_ceil(options.frames_per_pair)
                .min(options.max_pairs_per_shot.unwrap_or(usize::MAX));
            let stride = options.frame_stride.max(1);
            let (min_mult, max_mult) = (
                options.gap_min.div_ceil(stride),
                options.gap_max.min(shot.len() - 1) / stride,
            );
            if max_mult < min_mult {
                continue;
            }
            let mut rng = ChaCha8Rng::seed_from_u64(depthmine_dataset::seed::shot_seed(seed, shot.start));
            let mut chosen: Vec<FramePair> = Vec::with_capacity(budget);
            let mut attempts = 0;
            while chosen.len() < budget && attempts < 20 * budget {
                attempts += 1;
                let gap = stride * rng.random_range(min_mult..=max_mult);
                let first = shot.start + stride * rng.random_range(0..=(shot.len() - 1 - gap) / stride);
                let pair = FramePair {
                    first,
                    second: first + gap,
                };
                if !chosen.contains(&pair) {
                    chosen.push(pair);
                }
            }
            pairs.extend(chosen);
        }
        pairs.sort_by_key(|p| (p.second, p.first));
        pairs
    }

    #[test]
    fn shots_within_a_segment_get_the_pairs_of_the_whole_shot_plan() {
        let shots = [
            Shot { start: 0, end: 100 },
            Shot { start: 100, end: 103 },
            Shot { start: 103, end: 400 },
            Shot { start: 400, end: 409 },
            Shot { start: 409, end: 420 },
        ];
        for options in [
            PairOptions::default(),
            PairOptions {
                frame_stride: 1,
                frames_per_pair: 6,
                gap_min: 4,
                ..Default::default()
            },
            PairOptions {
                max_pairs_per_shot: Some(40),
                ..Default::default()
            },
        ] {
            assert!(shots.iter().all(|s| s.len() <= options.segment_frames));
            for seed in [0, 7, 1234] {
                assert_eq!(
                    plan_pairs(&shots, &options, seed),
                    whole_shot_plan(&shots, &options, seed),
                    "{options:?}, seed {seed}"
                );
            }
        }
    }

    #[test]
    fn pairs_stay_in_their_shot_with_gaps_in_range() {
        let shots = [
            Shot { start: 0, end: 100 },
            Shot { start: 100, end: 103 },
            Shot { start: 103, end: 1400 },
        ];
        let o = PairOptions::default();
        assert!(o.frame_stride > 1, "the default plan shares frames");
        let pairs = plan_pairs(&shots, &o, 7);
        for p in &pairs {
            let gap = p.second - p.first;
            assert!((o.gap_min..=o.gap_max).contains(&gap), "{p:?}");
            let shot = shots
                .iter()
                .find(|s| (s.start..s.end).contains(&p.first))
                .expect("in a shot");
            assert!(p.second < shot.end, "{p:?} crosses the cut at {}", shot.end);
            // On the stride grid of their shot, so pairs share frames.
            assert_eq!((p.first - shot.start) % o.frame_stride, 0, "{p:?}");
            assert_eq!(gap % o.frame_stride, 0, "{p:?}");
        }
        // The 3-frame shot is shorter than the smallest gap; budgets grow with the shot:
        // ⌈100/3⌉ = 34, and the long shot's segments ⌈300/3⌉ four times plus ⌈97/3⌉.
        assert_eq!(pairs.iter().filter(|p| p.first < 100).count(), 34);
        assert_eq!(pairs.iter().filter(|p| p.first >= 103).count(), 4 * 100 + 33);
        assert!(pairs
            .windows(2)
            .all(|w| (w[0].second, w[0].first) < (w[1].second, w[1].first)));
        // Pairs reach back across a segment's start (a later segment's first frames have
        // partners in the one before).
        let crossing = pairs.iter().filter(|p| p.first < 403 && p.second >= 403).count();
        assert!(crossing > 0);
        let frames: std::collections::BTreeSet<usize> = pairs.iter().flat_map(|p| [p.first, p.second]).collect();
        assert!(
            frames.len() < 2 * pairs.len() * 3 / 4,
            "{} frames for {} pairs",
            frames.len(),
            pairs.len()
        );
        assert_eq!(plan_pairs(&shots, &o, 7), pairs, "deterministic per seed");
        assert_ne!(plan_pairs(&shots, &o, 8), pairs, "the seed matters");
        // A cap binds on the long shot only, counted over its segments.
        let capped = PairOptions {
            max_pairs_per_shot: Some(150),
            ..o
        };
        let c = plan_pairs(&shots, &capped, 7);
        assert_eq!(c.iter().filter(|p| p.first < 100).count(), 34);
        assert_eq!(c.iter().filter(|p| p.first >= 103).count(), 150);
    }

    #[test]
    fn a_long_shot_gives_as_many_pairs_per_frame_as_a_short_one_across_its_length() {
        let o = PairOptions::default();
        let short = plan_pairs(&[Shot { start: 0, end: 300 }], &o, 3);
        let long = plan_pairs(&[Shot { start: 0, end: 3000 }], &o, 3);
        assert_eq!((short.len(), long.len()), (100, 1000));
        // Spread over the whole shot, not its start: every tenth of it has its share.
        for k in 0..10 {
            let n = long.iter().filter(|p| p.first / 300 == k).count();
            assert!((60..=140).contains(&n), "tenth {k}: {n} pairs");
        }
        let (min_steps, max_steps) = (o.gap_min / o.frame_stride, o.gap_max / o.frame_stride);
        for m in min_steps..=max_steps {
            let gap = m * o.frame_stride;
            let n = long.iter().filter(|p| p.second - p.first == gap).count();
            assert!((200..=300).contains(&n), "gap {gap}: {n} of 1000 pairs");
        }
    }

    #[test]
    fn frames_are_let_go_exactly_when_no_later_pair_can_use_them() {
        let o = PairOptions::default();
        let mut planner = PairPlanner::new(&o, 5);
        let shots = [Shot { start: 0, end: 60 }, Shot { start: 60, end: 1000 }];
        let mut planned: Vec<FramePair> = Vec::new();
        let mut released_at: Vec<(usize, usize)> = Vec::new();
        let (mut held, mut most_held) = (Vec::new(), 0);
        for shot in shots {
            for index in shot.start..shot.end {
                let f = planner.push(index == shot.start);
                assert_eq!(f.on_grid, (index - shot.start) % o.frame_stride == 0);
                assert!(
                    f.pairs.iter().all(|p| p.second < index),
                    "a pair waits for a later frame"
                );
                planned.extend(f.pairs);
                held.retain(|&h| {
                    let keep = planner.may_use_later(h);
                    if !keep {
                        released_at.push((h, index));
                    }
                    keep
                });
                if f.on_grid {
                    held.push(index);
                }
                most_held = most_held.max(held.len());
            }
        }
        planned.extend(planner.finish());
        assert_eq!(planned, plan_pairs(&shots, &o, 5), "online and offline plans agree");
        for (frame, at) in released_at {
            assert!(
                planned
                    .iter()
                    .all(|p| !(p.first == frame || p.second == frame) || p.second < at),
                "frame {frame} let go at {at} before a pair of it"
            );
        }
        // One segment's grid frames and the largest gap before it.
        assert!(
            most_held <= (o.segment_frames + o.gap_max) / o.frame_stride + 1,
            "{most_held} frames held"
        );
    }
}
