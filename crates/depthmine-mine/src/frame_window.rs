//! The frames pass 2 holds: each decoded frame that a planned pair needs, with its features,
//! until the last pair that uses it is done — so memory is bounded by the largest pair gap, not
//! by the video's length. And the planned pairs in the order their frames arrive.

use std::collections::BTreeMap;

use depthmine_features::Features;
use depthmine_video::Frame;

use crate::plan::FramePair;

/// A decoded frame, its SIFT features (`None`: not computed, or failed) and their time.
pub struct HeldFrame {
    /// The frame.
    pub frame: Frame,
    /// Its features, when the reconstructor needs them and SIFT succeeded.
    pub features: Option<Features>,
    /// Time spent on its features, ms.
    pub features_ms: f64,
}

/// The frames still needed by a pending pair.
pub struct FrameWindow {
    /// Frame → the latest frame it is paired with: it can go once that frame has arrived.
    last_use: BTreeMap<usize, usize>,
    held: BTreeMap<usize, HeldFrame>,
}

impl FrameWindow {
    /// A window for `pairs` (any order).
    pub fn new(pairs: &[FramePair]) -> Self {
        let mut last_use: BTreeMap<usize, usize> = BTreeMap::new();
        for p in pairs {
            for (f, other) in [(p.first, p.second), (p.second, p.first)] {
                let e = last_use.entry(f).or_insert(other);
                *e = (*e).max(other);
            }
        }
        Self {
            last_use,
            held: BTreeMap::new(),
        }
    }

    /// The last frame any planned pair uses (pass 2 need not decode further); `None` without
    /// pairs.
    pub fn last_wanted(&self) -> Option<usize> {
        self.last_use.keys().next_back().copied()
    }

    /// Whether a planned pair uses frame `index` (others are not kept at all).
    pub fn wants(&self, index: usize) -> bool {
        self.last_use.contains_key(&index)
    }

    /// Holds a frame.
    pub fn insert(&mut self, held: HeldFrame) {
        self.held.insert(held.frame.index, held);
    }

    /// A held frame.
    pub fn get(&self, index: usize) -> Option<&HeldFrame> {
        self.held.get(&index)
    }

    /// The latest frame held (`None` when none is).
    pub fn latest(&self) -> Option<usize> {
        self.held.keys().next_back().copied()
    }

    /// How many frames are held.
    pub fn len(&self) -> usize {
        self.held.len()
    }

    /// Whether no frame is held.
    pub fn is_empty(&self) -> bool {
        self.held.is_empty()
    }

    /// Removes and returns, in frame order, every held frame no pair after `latest` uses.
    pub fn release_done(&mut self, latest: usize) -> Vec<HeldFrame> {
        let done: Vec<usize> = self
            .held
            .keys()
            .copied()
            .filter(|f| self.last_use.get(f).is_none_or(|&l| l <= latest))
            .collect();
        done.iter().filter_map(|f| self.held.remove(f)).collect()
    }
}

/// The planned pairs, sorted by (second, first), handed out as their later frame arrives.
pub struct PairSchedule {
    pairs: Vec<FramePair>,
    next: usize,
}

impl PairSchedule {
    /// A schedule of `pairs`, which must be sorted by `(second, first)` (as
    /// [`crate::plan::plan_pairs`] returns them).
    pub fn new(pairs: Vec<FramePair>) -> Self {
        Self { pairs, next: 0 }
    }

    /// The pairs not handed out yet whose later frame is at most `latest`.
    pub fn ready(&mut self, latest: usize) -> &[FramePair] {
        let start = self.next;
        self.next += self.pairs[start..].iter().take_while(|p| p.second <= latest).count();
        &self.pairs[start..self.next]
    }

    /// Whether every pair has been handed out.
    pub fn is_done(&self) -> bool {
        self.next == self.pairs.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use depthmine_video::FrameSize;

    fn frame(index: usize) -> HeldFrame {
        HeldFrame {
            frame: Frame {
                index,
                size: FrameSize { width: 2, height: 2 },
                rgb: vec![0; 12],
                time_s: None,
            },
            features: None,
            features_ms: 0.0,
        }
    }

    #[test]
    fn frames_stay_exactly_as_long_as_a_pair_needs_them() {
        let pairs = vec![
            FramePair { first: 0, second: 4 },
            FramePair { first: 2, second: 6 },
            FramePair { first: 0, second: 8 },
        ];
        let mut window = FrameWindow::new(&pairs);
        let mut schedule = PairSchedule::new(pairs);
        assert!(window.wants(0) && window.wants(6) && !window.wants(1));
        for k in [0, 2, 4] {
            window.insert(frame(k));
        }
        assert_eq!(schedule.ready(4), &[FramePair { first: 0, second: 4 }]);
        // 4 is done (its only pair is), 0 and 2 wait for 8 and 6.
        let released: Vec<usize> = window.release_done(4).iter().map(|h| h.frame.index).collect();
        assert_eq!(released, vec![4]);
        assert_eq!(window.len(), 2);
        window.insert(frame(6));
        assert_eq!(schedule.ready(6), &[FramePair { first: 2, second: 6 }]);
        let released: Vec<usize> = window.release_done(6).iter().map(|h| h.frame.index).collect();
        assert_eq!(released, vec![2, 6]);
        assert!(!schedule.is_done());
        window.insert(frame(8));
        assert_eq!(window.latest(), Some(8));
        assert_eq!(schedule.ready(usize::MAX).len(), 1);
        assert!(schedule.is_done());
        assert_eq!(window.release_done(8).len(), 2);
        assert!(window.is_empty());
    }
}
