//! The frames the single pass holds: each decoded frame on its shot's pair grid, with its
//! features once a pair needs them, until no later pair can use it — so memory is bounded by
//! the largest pair gap, not by the video's length.

use std::collections::BTreeMap;

use depthmine_features::Features;
use depthmine_video::Frame;

/// A decoded frame, its preview, its SIFT features (computed once, when a first pair of it is
/// planned) and their time.
pub struct HeldFrame {
    /// The frame.
    pub frame: Frame,
    /// The same frame at about half the size, for the pre-screen (when the source gave one).
    pub preview: Option<Frame>,
    /// Its features, when SIFT ran on it and succeeded.
    pub features: Option<Features>,
    /// Whether SIFT ran on it (whatever the outcome).
    pub sifted: bool,
    /// Time spent on its features, ms.
    pub features_ms: f64,
}

impl HeldFrame {
    /// The frame with its preview.
    pub fn with_preview(frame: Frame, preview: Frame) -> Self {
        Self {
            preview: Some(preview),
            ..Self::new(frame)
        }
    }

    /// A frame without features yet.
    pub fn new(frame: Frame) -> Self {
        Self {
            frame,
            preview: None,
            features: None,
            sifted: false,
            features_ms: 0.0,
        }
    }
}

/// The frames a pair may still need, by frame index.
#[derive(Default)]
pub struct FrameWindow {
    held: BTreeMap<usize, HeldFrame>,
}

impl FrameWindow {
    /// An empty window.
    pub fn new() -> Self {
        Self::default()
    }

    /// Holds a frame.
    pub fn insert(&mut self, held: HeldFrame) {
        self.held.insert(held.frame.index, held);
    }

    /// A held frame.
    pub fn get(&self, index: usize) -> Option<&HeldFrame> {
        self.held.get(&index)
    }

    /// Takes out the held frames among `indices` that SIFT has not run on (to extract their
    /// features in parallel and [`FrameWindow::insert`] them back), in frame order.
    pub fn take_unsifted(&mut self, indices: impl IntoIterator<Item = usize>) -> Vec<HeldFrame> {
        let wanted: std::collections::BTreeSet<usize> = indices
            .into_iter()
            .filter(|i| self.held.get(i).is_some_and(|h| !h.sifted))
            .collect();
        wanted.iter().filter_map(|i| self.held.remove(i)).collect()
    }

    /// How many frames are held.
    pub fn len(&self) -> usize {
        self.held.len()
    }

    /// Whether no frame is held.
    pub fn is_empty(&self) -> bool {
        self.held.is_empty()
    }

    /// Removes and returns, in frame order, every held frame for which `needed` is false.
    pub fn release(&mut self, needed: impl Fn(usize) -> bool) -> Vec<HeldFrame> {
        let done: Vec<usize> = self.held.keys().copied().filter(|&f| !needed(f)).collect();
        done.iter().filter_map(|f| self.held.remove(f)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use depthmine_video::FrameSize;

    fn frame(index: usize) -> HeldFrame {
        HeldFrame::new(Frame {
            index,
            size: FrameSize { width: 2, height: 2 },
            rgb: vec![0; 12],
            time_s: None,
        })
    }

    #[test]
    fn frames_are_sifted_once_and_released_when_not_needed() {
        let mut window = FrameWindow::new();
        for k in [0, 4, 8] {
            window.insert(frame(k));
        }
        let taken = window.take_unsifted([8, 0, 12]);
        assert_eq!(taken.iter().map(|h| h.frame.index).collect::<Vec<_>>(), vec![0, 8]);
        assert_eq!(window.len(), 1);
        for mut h in taken {
            h.sifted = true;
            window.insert(h);
        }
        assert!(window.take_unsifted([0, 4, 8]).iter().map(|h| h.frame.index).eq([4]));
        assert_eq!(window.len(), 2);
        let released: Vec<usize> = window.release(|f| f >= 8).iter().map(|h| h.frame.index).collect();
        assert_eq!(released, vec![0]);
        assert!(window.get(8).is_some_and(|h| h.sifted));
        assert_eq!(window.release(|_| false).len(), 1);
        assert!(window.is_empty());
    }
}
