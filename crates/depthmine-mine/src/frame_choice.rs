//! The choice per frame: of the kept reconstructions a frame is in, the one its relative-depth
//! pairs come from ([`FrameChoice`]: the best score, or the most points).

use std::collections::HashMap;
use std::sync::Arc;

use depthmine_dataset::manifest::PairTimings;
use depthmine_dataset::ReconstructionRecord;

use crate::options::FrameChoice;
use crate::pair_job::PairGeometry;
use crate::plan::FramePair;

/// The best kept reconstruction a frame is in so far.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// Its QANet score.
    pub score: f64,
    /// What [`FrameChoice`] ranks by: the score or the number of points.
    pub rank: f64,
    /// The reconstruction (shared by both frames of its pair).
    pub record: Arc<ReconstructionRecord>,
    /// Which view of the reconstruction the frame is: 0 (first) or 1 (second).
    pub view: usize,
    /// The other frame of the pair.
    pub paired_frame: usize,
    /// The pair's stage times.
    pub timings: PairTimings,
    /// Its geometry, when the run keeps COLMAP models.
    pub geometry: Option<Arc<PairGeometry>>,
}

/// The best candidate per frame (and, when asked, the others).
pub struct BestPerFrame {
    choice: FrameChoice,
    best: HashMap<usize, Candidate>,
    /// The candidates that lost, per frame, in the order offered; `None`: not kept.
    others: Option<HashMap<usize, Vec<Candidate>>>,
}

impl BestPerFrame {
    /// Empty, ranking by `choice`.
    pub fn new(choice: FrameChoice) -> Self {
        Self {
            choice,
            best: HashMap::new(),
            others: None,
        }
    }

    /// Also keeps every frame's other candidates ([`Self::take_others`]): a keep rule that is
    /// not monotone in the score (`RankBy::ScoreAndAgreement`) may need one of them instead.
    pub fn keeping_others(mut self) -> Self {
        self.others = Some(HashMap::new());
        self
    }

    /// Offers a kept reconstruction of `pair` to both its frames; each keeps it when it ranks
    /// strictly higher than what the frame has (so the earlier pair wins a tie).
    pub fn offer(
        &mut self,
        pair: FramePair,
        record: ReconstructionRecord,
        score: f64,
        timings: PairTimings,
        geometry: Option<Arc<PairGeometry>>,
    ) {
        let rank = match self.choice {
            FrameChoice::BestScore => score,
            FrameChoice::MostPoints => record.points.len() as f64,
        };
        let record = Arc::new(record);
        for (view, frame, other) in [(0, pair.first, pair.second), (1, pair.second, pair.first)] {
            let wins = self.best.get(&frame).is_none_or(|c| rank > c.rank);
            if !wins && self.others.is_none() {
                continue;
            }
            let candidate = Candidate {
                score,
                rank,
                record: Arc::clone(&record),
                view,
                paired_frame: other,
                timings,
                geometry: geometry.clone(),
            };
            let loser = if wins {
                self.best.insert(frame, candidate)
            } else {
                Some(candidate)
            };
            if let (Some(others), Some(loser)) = (&mut self.others, loser) {
                others.entry(frame).or_default().push(loser);
            }
        }
    }

    /// Takes the frame's candidate out (the frame is done).
    pub fn take(&mut self, frame: usize) -> Option<Candidate> {
        self.best.remove(&frame)
    }

    /// Takes the frame's other candidates out, best first (ties in the order offered); empty
    /// unless [`Self::keeping_others`].
    pub fn take_others(&mut self, frame: usize) -> Vec<Candidate> {
        let mut others = self.others.as_mut().and_then(|o| o.remove(&frame)).unwrap_or_default();
        // Stable: equal ranks stay in the order offered.
        others.sort_by(|a, b| b.rank.total_cmp(&a.rank));
        others
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use depthmine_dataset::{PointRecord, TimingsRecord};

    fn record(points: usize) -> ReconstructionRecord {
        let p = PointRecord {
            x1: 0.0,
            y1: 0.0,
            x2: 0.0,
            y2: 0.0,
            depth1: Some(1.0),
            depth2: Some(1.0),
            sampson_px: 0.0,
            tri_angle_deg: 1.0,
        };
        ReconstructionRecord {
            sequence: "s".into(),
            frames: [0, 1],
            width: 4,
            height: 4,
            focal_px: 4.0,
            focal_observable: true,
            mean_reproj_error_px: 0.1,
            num_matches: points,
            points: vec![p; points],
            gt_quality: None,
            scenario: None,
            timings_ms: TimingsRecord::default(),
        }
    }

    #[test]
    fn each_frame_keeps_its_best_and_ties_go_to_the_first() {
        let pair = |first, second| FramePair { first, second };
        let mut by_score = BestPerFrame::new(FrameChoice::BestScore);
        by_score.offer(pair(0, 5), record(10), 2.0, PairTimings::default(), None);
        by_score.offer(pair(5, 9), record(50), 3.0, PairTimings::default(), None);
        by_score.offer(pair(0, 9), record(90), 2.0, PairTimings::default(), None);
        let c = by_score.take(5).expect("frame 5");
        assert_eq!((c.score, c.view, c.paired_frame), (3.0, 0, 9));
        assert_eq!(
            by_score.take(0).expect("frame 0").paired_frame,
            5,
            "a tie keeps the first"
        );
        assert_eq!(by_score.take(9).expect("frame 9").paired_frame, 5);
        assert!(by_score.take(9).is_none(), "taken");
        let mut by_points = BestPerFrame::new(FrameChoice::MostPoints);
        by_points.offer(pair(0, 5), record(10), 9.0, PairTimings::default(), None);
        by_points.offer(pair(0, 9), record(90), 1.0, PairTimings::default(), None);
        assert_eq!(by_points.take(0).expect("frame 0").paired_frame, 9);
        assert!(by_points.take_others(0).is_empty(), "not kept unless asked");
        let mut all = BestPerFrame::new(FrameChoice::BestScore).keeping_others();
        all.offer(pair(0, 5), record(10), 2.0, PairTimings::default(), None);
        all.offer(pair(0, 9), record(90), 4.0, PairTimings::default(), None);
        all.offer(pair(0, 7), record(30), 3.0, PairTimings::default(), None);
        all.offer(pair(0, 8), record(30), 2.0, PairTimings::default(), None);
        assert_eq!(all.take(0).expect("frame 0").paired_frame, 9);
        let others: Vec<usize> = all.take_others(0).iter().map(|c| c.paired_frame).collect();
        assert_eq!(others, vec![7, 5, 8], "best first, a tie in the order offered");
        assert!(all.take_others(0).is_empty(), "taken");
        assert!(all.take_others(5).is_empty(), "frame 5 had one candidate");
    }
}
