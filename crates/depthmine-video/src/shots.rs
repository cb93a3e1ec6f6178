//! Hard-cut shot detection. Each frame gets a colour histogram (16 bins per RGB channel) and
//! a 16×16 luma thumbnail; a cut is declared between two frames when both change a lot and
//! much more than the recent frame-to-frame change (so fast motion is not a cut), and a shot
//! is at least `min_shot_frames` long (a flash is not two cuts).

use serde::{Deserialize, Serialize};

use crate::frame::Frame;

/// Options of the shot detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShotOptions {
    /// Histogram distance (half the L1 distance of normalised histograms, 0..1) above which a
    /// frame change may be a cut. Default 0.15.
    pub histogram_threshold: f64,
    /// Mean absolute thumbnail difference (0..255) above which a change may be a cut. Default 25.
    pub thumbnail_threshold: f64,
    /// A cut must also exceed this multiple of the median change over the last frames. Default 2.5.
    /// (On `bikes.mp4` the cuts change the thumbnail by 40–80 and the histogram by 0.19–0.70;
    /// within its shots, with fast motion, by at most 18 and 0.11.)
    pub relative_factor: f64,
    /// Shortest shot, in frames. Default 5.
    pub min_shot_frames: usize,
}

impl Default for ShotOptions {
    fn default() -> Self {
        Self {
            histogram_threshold: 0.15,
            thumbnail_threshold: 25.0,
            relative_factor: 2.5,
            min_shot_frames: 5,
        }
    }
}

/// Frames `start..end` (0-based, end exclusive) of one shot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shot {
    /// First frame.
    pub start: usize,
    /// One past the last frame.
    pub end: usize,
}

impl Shot {
    /// Frames in the shot.
    pub fn len(&self) -> usize {
        self.end - self.start
    }

    /// Whether it has no frame.
    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }
}

const BINS: usize = 16;
const THUMB: usize = 16;
const HISTORY: usize = 8;

struct Signature {
    histogram: [f32; 3 * BINS],
    thumbnail: [f32; THUMB * THUMB],
}

fn signature(frame: &Frame) -> Signature {
    let (w, h) = (frame.size.width as usize, frame.size.height as usize);
    let mut histogram = [0f32; 3 * BINS];
    let mut thumbnail = [0f32; THUMB * THUMB];
    let mut counts = [0u32; THUMB * THUMB];
    // Every other pixel in each direction is plenty for a histogram.
    for y in (0..h).step_by(2) {
        let ty = y * THUMB / h;
        for x in (0..w).step_by(2) {
            let p = &frame.rgb[(y * w + x) * 3..(y * w + x) * 3 + 3];
            for c in 0..3 {
                histogram[c * BINS + usize::from(p[c]) * BINS / 256] += 1.0;
            }
            let t = ty * THUMB + x * THUMB / w;
            thumbnail[t] += 0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]);
            counts[t] += 1;
        }
    }
    let n: f32 = histogram[..BINS].iter().sum::<f32>().max(1.0);
    histogram.iter_mut().for_each(|v| *v /= n);
    for (t, c) in thumbnail.iter_mut().zip(counts) {
        *t /= c.max(1) as f32;
    }
    Signature { histogram, thumbnail }
}

/// The change between two frames: (histogram distance 0..1, mean absolute thumbnail difference).
fn change(a: &Signature, b: &Signature) -> (f64, f64) {
    let hist: f32 = a
        .histogram
        .iter()
        .zip(&b.histogram)
        .map(|(x, y)| (x - y).abs())
        .sum::<f32>()
        / 6.0;
    let thumb: f32 = a
        .thumbnail
        .iter()
        .zip(&b.thumbnail)
        .map(|(x, y)| (x - y).abs())
        .sum::<f32>()
        / (THUMB * THUMB) as f32;
    (f64::from(hist), f64::from(thumb))
}

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// Streaming detector: feed frames in order, then [`ShotDetector::finish`].
pub struct ShotDetector {
    options: ShotOptions,
    previous: Option<Signature>,
    recent_hist: Vec<f64>,
    recent_thumb: Vec<f64>,
    shot_start: usize,
    frames: usize,
    shots: Vec<Shot>,
}

impl ShotDetector {
    /// A detector with `options`; push frames in order, then [`ShotDetector::finish`].
    pub fn new(options: ShotOptions) -> Self {
        Self {
            options,
            previous: None,
            recent_hist: Vec::new(),
            recent_thumb: Vec::new(),
            shot_start: 0,
            frames: 0,
            shots: Vec::new(),
        }
    }

    /// Feeds the next frame; returns true when a new shot starts at it.
    pub fn push(&mut self, frame: &Frame) -> bool {
        let sig = signature(frame);
        let index = self.frames;
        self.frames += 1;
        let Some(prev) = self.previous.replace(sig) else {
            return false;
        };
        let (hist, thumb) = change(&prev, self.previous.as_ref().unwrap_or(&prev));
        let o = &self.options;
        let cut = hist > o.histogram_threshold.max(o.relative_factor * median(&self.recent_hist))
            && thumb
                > o.thumbnail_threshold
                    .max(o.relative_factor * median(&self.recent_thumb))
            || hist > 2.0 * o.histogram_threshold && thumb > 2.0 * o.thumbnail_threshold;
        // (the second rule: a change this large is a cut even right after fast motion)
        let cut = cut && index - self.shot_start >= o.min_shot_frames;
        if cut {
            self.shots.push(Shot {
                start: self.shot_start,
                end: index,
            });
            self.shot_start = index;
            self.recent_hist.clear();
            self.recent_thumb.clear();
        } else {
            for (buf, v) in [(&mut self.recent_hist, hist), (&mut self.recent_thumb, thumb)] {
                buf.push(v);
                if buf.len() > HISTORY {
                    buf.remove(0);
                }
            }
        }
        cut
    }

    /// The shots of all frames fed so far.
    pub fn finish(mut self) -> Vec<Shot> {
        if self.frames > self.shot_start {
            self.shots.push(Shot {
                start: self.shot_start,
                end: self.frames,
            });
        }
        self.shots
    }
}

/// Shots of a whole frame sequence.
pub fn detect_shots<'a>(frames: impl IntoIterator<Item = &'a Frame>, options: &ShotOptions) -> Vec<Shot> {
    let mut d = ShotDetector::new(*options);
    for f in frames {
        d.push(f);
    }
    d.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FrameSize;

    /// A textured frame whose pattern shifts with `t` (camera motion) and whose palette is `scene`.
    fn frame(index: usize, t: usize, scene: u8) -> Frame {
        let (w, h) = (64usize, 48usize);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let v = (((x + t) / 4 + y / 4) % 2) as u8;
                let base = [[250u8, 230, 40], [20, 30, 120], [200, 60, 60]][usize::from(scene) % 3];
                for c in base {
                    rgb.push(if v == 1 { c } else { c / 3 });
                }
            }
        }
        Frame {
            index,
            size: FrameSize {
                width: w as u32,
                height: h as u32,
            },
            rgb,
            time_s: None,
        }
    }

    #[test]
    fn finds_cuts_between_scenes_and_not_within_moving_shots() {
        let mut frames = Vec::new();
        for (scene, len) in [(0u8, 20usize), (1, 15), (2, 12)] {
            for t in 0..len {
                frames.push(frame(frames.len(), t, scene));
            }
        }
        let shots = detect_shots(&frames, &ShotOptions::default());
        assert_eq!(
            shots,
            vec![
                Shot { start: 0, end: 20 },
                Shot { start: 20, end: 35 },
                Shot { start: 35, end: 47 }
            ]
        );
    }

    #[test]
    fn one_static_shot_and_empty_input() {
        let frames: Vec<Frame> = (0..10).map(|i| frame(i, 0, 0)).collect();
        assert_eq!(
            detect_shots(&frames, &ShotOptions::default()),
            vec![Shot { start: 0, end: 10 }]
        );
        assert!(detect_shots(&[], &ShotOptions::default()).is_empty());
    }
}
