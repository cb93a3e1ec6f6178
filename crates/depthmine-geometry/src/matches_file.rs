//! The matches file `M.json`: `{"width": W, "height": H, "matches": [[x1, y1, x2, y2], ...]}`,
//! pixels, (0, 0) at the centre of the top-left pixel. Parsing validates everything a
//! reconstruction relies on, so a bad file fails here with a message, not later.

use serde::{Deserialize, Serialize};

use crate::types::{ImageSize, Match};

/// Largest image side accepted (absurd sizes are refused before any work).
pub const MAX_IMAGE_SIDE: u32 = 1 << 16;
/// Fewest matches a two-view reconstruction can use.
pub const MIN_MATCHES: usize = 8;
/// How far (px) a match may lie outside the pixel area and still be accepted: subpixel
/// matchers place keypoints up to a pixel or so past the border, and COLMAP's convention
/// (pixel centres at +0.5) moves every coordinate by half a pixel.
pub const IMAGE_MARGIN_PX: f64 = 2.0;

/// Whether (x, y) lies more than [`IMAGE_MARGIN_PX`] outside a `width`×`height` image whose
/// pixel centres run from 0 to side − 1 (the pixel area is [−½, side − ½]).
pub fn far_outside_image(x: f64, y: f64, width: u32, height: u32) -> bool {
    let lo = -0.5 - IMAGE_MARGIN_PX;
    x < lo || y < lo || x > f64::from(width) - 0.5 + IMAGE_MARGIN_PX || y > f64::from(height) - 0.5 + IMAGE_MARGIN_PX
}

/// Whether (x, y) lies outside the pixel area at all (but maybe within the margin).
fn outside_pixel_area(x: f64, y: f64, width: u32, height: u32) -> bool {
    x < -0.5 || y < -0.5 || x > f64::from(width) - 0.5 || y > f64::from(height) - 0.5
}

/// A matches file: the image size and the matches `[x1, y1, x2, y2]` in pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MatchesFile {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Matches `[x1, y1, x2, y2]`, pixels ((0, 0) is the centre of the top-left pixel).
    pub matches: Vec<[f64; 4]>,
}

/// Why a matches file was refused.
#[derive(Debug, thiserror::Error)]
pub enum MatchesFileError {
    /// Not the JSON of a matches file.
    #[error("not a valid matches file: {0}")]
    Json(#[from] serde_json::Error),
    /// The image size is zero.
    #[error("image size {width}×{height} is empty")]
    EmptyImage {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// The image size is larger than any real image.
    #[error("image size {width}×{height} is absurd (at most {MAX_IMAGE_SIDE} per side)")]
    AbsurdImage {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// Matches with a NaN or infinite coordinate.
    #[error("{count} matches have a non-finite coordinate (first: match {index}); {far_outside} lie more than {IMAGE_MARGIN_PX} px outside the image")]
    NonFinite {
        /// How many.
        count: usize,
        /// Index of the first.
        index: usize,
        /// How many others lie far outside the image.
        far_outside: usize,
    },
    /// Matches more than `IMAGE_MARGIN_PX` outside the image.
    #[error("{count} matches lie more than {IMAGE_MARGIN_PX} px outside the {width}×{height} image (first: match {index} {coords:?})")]
    OutsideImage {
        /// How many.
        count: usize,
        /// Index of the first.
        index: usize,
        /// Its coordinates `[x1, y1, x2, y2]`.
        coords: [f64; 4],
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
    },
    /// Fewer matches than any reconstruction needs.
    #[error("{found} matches, at least {MIN_MATCHES} needed")]
    TooFewMatches {
        /// How many there are.
        found: usize,
    },
}

impl MatchesFile {
    /// The file of `matches` on an image of `size`.
    pub fn from_matches(size: ImageSize, matches: &[Match]) -> Self {
        Self {
            width: size.width,
            height: size.height,
            matches: matches
                .iter()
                .map(|m| {
                    [
                        m.point_in_image1.x,
                        m.point_in_image1.y,
                        m.point_in_image2.x,
                        m.point_in_image2.y,
                    ]
                })
                .collect(),
        }
    }

    /// The image size.
    pub fn size(&self) -> ImageSize {
        ImageSize::new(self.width, self.height)
    }

    /// The matches, as the two-view engine takes them.
    pub fn to_matches(&self) -> Vec<Match> {
        self.matches
            .iter()
            .map(|m| Match::new(m[0], m[1], m[2], m[3]))
            .collect()
    }

    /// Parses and validates (with [`MatchesFile::validate`]).
    pub fn parse(text: &str) -> Result<Self, MatchesFileError> {
        let file: MatchesFile = serde_json::from_str(text)?;
        file.validate()?;
        Ok(file)
    }

    /// Compact JSON; [`MatchesFile::parse`] gives back exactly the same values.
    pub fn to_json(&self) -> String {
        // Serialising plain numbers and arrays cannot fail.
        serde_json::to_string(self).unwrap_or_default()
    }

    /// How many matches lie outside the pixel area but within [`IMAGE_MARGIN_PX`] (accepted).
    pub fn count_in_margin(&self) -> usize {
        let (w, h) = (self.width, self.height);
        self.matches
            .iter()
            .filter(|m| m.iter().all(|v| v.is_finite()))
            .filter(|m| outside_pixel_area(m[0], m[1], w, h) || outside_pixel_area(m[2], m[3], w, h))
            .filter(|m| !far_outside_image(m[0], m[1], w, h) && !far_outside_image(m[2], m[3], w, h))
            .count()
    }

    /// Size in range, every coordinate finite and inside the image up to [`IMAGE_MARGIN_PX`],
    /// at least 8 matches. The error counts every bad match, not just the first.
    pub fn validate(&self) -> Result<(), MatchesFileError> {
        let (width, height) = (self.width, self.height);
        if width == 0 || height == 0 {
            return Err(MatchesFileError::EmptyImage { width, height });
        }
        if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
            return Err(MatchesFileError::AbsurdImage { width, height });
        }
        let non_finite: Vec<usize> = (0..self.matches.len())
            .filter(|&i| !self.matches[i].iter().all(|v| v.is_finite()))
            .collect();
        let far: Vec<usize> = (0..self.matches.len())
            .filter(|&i| {
                let m = &self.matches[i];
                m.iter().all(|v| v.is_finite())
                    && (far_outside_image(m[0], m[1], width, height) || far_outside_image(m[2], m[3], width, height))
            })
            .collect();
        if let Some(&index) = non_finite.first() {
            return Err(MatchesFileError::NonFinite {
                count: non_finite.len(),
                index,
                far_outside: far.len(),
            });
        }
        if let Some(&index) = far.first() {
            return Err(MatchesFileError::OutsideImage {
                count: far.len(),
                index,
                coords: self.matches[index],
                width,
                height,
            });
        }
        if self.matches.len() < MIN_MATCHES {
            return Err(MatchesFileError::TooFewMatches {
                found: self.matches.len(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> MatchesFile {
        MatchesFile {
            width: 64,
            height: 48,
            matches: (0..10).map(|i| [i as f64, 1.5, i as f64 + 0.25, 2.0]).collect(),
        }
    }

    #[test]
    fn json_round_trip_is_exact() {
        let f = MatchesFile {
            width: 64,
            height: 48,
            matches: (0..10)
                .map(|i| [i as f64 * 0.1 + 1.0 / 3.0, 1.5, 2.0 / 7.0, 2.0])
                .collect(),
        };
        assert_eq!(MatchesFile::parse(&f.to_json()).expect("parse"), f);
    }

    #[test]
    fn bad_files_are_clear_errors() {
        let err = |text: &str| MatchesFile::parse(text).expect_err("must fail").to_string();
        assert!(err("{\"width\": 64, \"height\": 48, \"matc").contains("not a valid matches file"));
        assert!(err("garbage").contains("not a valid"));
        assert!(err("{\"width\": 0, \"height\": 48, \"matches\": []}").contains("empty"));
        assert!(err("{\"width\": 64, \"height\": 48, \"matches\": [[1,2,3,4]]}").contains("at least 8"));
        assert!(err("{\"width\": 64, \"height\": 48, \"matches\": [[1,2,3]]}").contains("not a valid"));
        assert!(err("{\"width\": 64, \"height\": 48, \"matches\": [[1,2,3,null]]}").contains("not a valid"));
        assert!(err("{\"width\": 64, \"height\": 48, \"matches\": [[1,2,3,1e999]]}").contains("not a valid"));
        let mut f = sample();
        f.matches[2][1] = f64::NAN;
        assert!(f.validate().expect_err("must fail").to_string().contains("non-finite"));
        f.matches[2][1] = 100.0;
        assert!(f.validate().expect_err("must fail").to_string().contains("outside"));
    }

    /// Issue #12, finding 10: one match 0.2–1.3 px past the border refused the whole file.
    #[test]
    fn matches_just_past_the_border_are_accepted_and_far_ones_counted() {
        let mut f = sample();
        f.matches[0] = [-1.8, 0.0, 64.2, 47.9];
        f.matches[1] = [10.0, 48.5, 10.0, -2.4];
        assert!(f.validate().is_ok());
        assert_eq!(f.count_in_margin(), 2);
        f.matches[3] = [-2.6, 0.0, 1.0, 1.0];
        f.matches[4] = [1.0, 1.0, 1.0, 51.0];
        let e = f.validate().expect_err("far outside").to_string();
        assert!(
            e.contains("2 matches lie more than 2 px outside") && e.contains("match 3"),
            "{e}"
        );
        f.matches[5][0] = f64::INFINITY;
        let e = f.validate().expect_err("non-finite").to_string();
        assert!(
            e.contains("1 matches have a non-finite") && e.contains("2 lie more than"),
            "{e}"
        );
    }
}
