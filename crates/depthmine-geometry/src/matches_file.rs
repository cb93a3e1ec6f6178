//! The matches file `M.json`: `{"width": W, "height": H, "matches": [[x1, y1, x2, y2], ...]}`,
//! pixels, (0, 0) at the centre of the top-left pixel. Parsing validates everything a
//! reconstruction relies on, so a bad file fails here with a message, not later.

use serde::{Deserialize, Serialize};

use crate::types::{ImageSize, Match};

/// Largest image side accepted (absurd sizes are refused before any work).
pub const MAX_IMAGE_SIDE: u32 = 1 << 16;
/// Fewest matches a two-view reconstruction can use.
pub const MIN_MATCHES: usize = 8;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MatchesFile {
    pub width: u32,
    pub height: u32,
    pub matches: Vec<[f64; 4]>,
}

#[derive(Debug, thiserror::Error)]
pub enum MatchesFileError {
    #[error("not a valid matches file: {0}")]
    Json(#[from] serde_json::Error),
    #[error("image size {width}×{height} is empty")]
    EmptyImage { width: u32, height: u32 },
    #[error("image size {width}×{height} is absurd (at most {MAX_IMAGE_SIDE} per side)")]
    AbsurdImage { width: u32, height: u32 },
    #[error("match {index} has a non-finite coordinate")]
    NonFinite { index: usize },
    #[error("match {index} {coords:?} lies outside the {width}×{height} image")]
    OutsideImage {
        index: usize,
        coords: [f64; 4],
        width: u32,
        height: u32,
    },
    #[error("{found} matches, at least {MIN_MATCHES} needed")]
    TooFewMatches { found: usize },
}

impl MatchesFile {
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

    pub fn size(&self) -> ImageSize {
        ImageSize::new(self.width, self.height)
    }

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

    /// Size in range, every coordinate finite and inside the image (±½ px), at least 8 matches.
    pub fn validate(&self) -> Result<(), MatchesFileError> {
        let (width, height) = (self.width, self.height);
        if width == 0 || height == 0 {
            return Err(MatchesFileError::EmptyImage { width, height });
        }
        if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
            return Err(MatchesFileError::AbsurdImage { width, height });
        }
        let (w, h) = (f64::from(width), f64::from(height));
        for (index, m) in self.matches.iter().enumerate() {
            if !m.iter().all(|v| v.is_finite()) {
                return Err(MatchesFileError::NonFinite { index });
            }
            let outside = |x: f64, y: f64| x < -0.5 || y < -0.5 || x > w - 0.5 || y > h - 0.5;
            if outside(m[0], m[1]) || outside(m[2], m[3]) {
                return Err(MatchesFileError::OutsideImage {
                    index,
                    coords: *m,
                    width,
                    height,
                });
            }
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
}
