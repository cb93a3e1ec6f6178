//! A decoded frame at working size.

use serde::{Deserialize, Serialize};

/// A frame's size, pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameSize {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

impl FrameSize {
    /// The size whose long side is at most `max_long_side` (never upscaled), aspect kept,
    /// both sides even (what most codecs and the JPEG writer like best) and ≥ 2.
    pub fn fit_long_side(self, max_long_side: Option<u32>) -> FrameSize {
        let long = self.width.max(self.height);
        match max_long_side {
            Some(m) if m > 0 && long > m => {
                let s = f64::from(m) / f64::from(long);
                let even = |v: u32| ((f64::from(v) * s / 2.0).round() as u32 * 2).max(2);
                FrameSize {
                    width: even(self.width),
                    height: even(self.height),
                }
            }
            _ => self,
        }
    }
}

/// One frame: tightly packed RGB8 rows, `index` = 0-based position among the decoded frames.
#[derive(Debug, Clone)]
pub struct Frame {
    /// 0-based position among the decoded frames.
    pub index: usize,
    /// Working size.
    pub size: FrameSize,
    /// Tightly packed RGB8 rows.
    pub rgb: Vec<u8>,
    /// Presentation time in seconds, where the container gives one.
    pub time_s: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_long_side_keeps_aspect_and_never_upscales() {
        let s = FrameSize {
            width: 1920,
            height: 1080,
        };
        assert_eq!(
            s.fit_long_side(Some(640)),
            FrameSize {
                width: 640,
                height: 360
            }
        );
        assert_eq!(s.fit_long_side(None), s);
        let small = FrameSize {
            width: 176,
            height: 144,
        };
        assert_eq!(small.fit_long_side(Some(640)), small);
        let tall = FrameSize {
            width: 1080,
            height: 1920,
        };
        assert_eq!(
            tall.fit_long_side(Some(640)),
            FrameSize {
                width: 360,
                height: 640
            }
        );
    }
}
