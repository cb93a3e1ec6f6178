//! Trivial depth-order rules, the baselines every WHDR needs beside it: "the lower point in
//! the image is closer" (ground planes, floors and roads make it hard to beat on real footage)
//! and a seeded coin flip (≈ 50 %). They see only the pairs' coordinates.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::data::Sample;
use crate::whdr::{whdr_of, WhdrReport};

/// A rule that orders a pair without looking at the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthRule {
    /// The point lower in the image (larger y) is closer; a pair on one row is a tie (wrong).
    LowerIsCloser,
    /// A fair coin, seeded.
    Random,
}

impl DepthRule {
    /// Every rule.
    pub const ALL: [DepthRule; 2] = [DepthRule::LowerIsCloser, DepthRule::Random];

    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            DepthRule::LowerIsCloser => "lower_is_closer",
            DepthRule::Random => "random",
        }
    }
}

/// WHDR of `rule` on every ordinal pair of `samples` (the pairs `depth eval` scores), with the
/// same counting as [`crate::whdr`]: pairs labelled equal are skipped, a tie is wrong.
pub fn rule_whdr(samples: &[Sample], rule: DepthRule, seed: u64) -> WhdrReport {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    whdr_of(samples.iter().flat_map(|s| &s.pairs), |p| match rule {
        // A farther than B when A is higher in the image (smaller y).
        DepthRule::LowerIsCloser => match p.y_b.total_cmp(&p.y_a) {
            std::cmp::Ordering::Greater => 1,
            std::cmp::Ordering::Less => -1,
            std::cmp::Ordering::Equal => 0,
        },
        DepthRule::Random => {
            if rng.random_bool(0.5) {
                1
            } else {
                -1
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::PointPair;

    fn pair(ya: f32, yb: f32, relation: i8) -> PointPair {
        PointPair {
            y_a: ya,
            x_a: 0.5,
            y_b: yb,
            x_b: 0.5,
            relation,
        }
    }

    #[test]
    fn lower_is_closer_by_hand_and_random_near_half() {
        let sample = Sample {
            image: "x.png".into(),
            pairs: vec![
                pair(0.2, 0.8, 1),  // A higher → farther: right
                pair(0.2, 0.8, -1), // wrong
                pair(0.9, 0.1, -1), // A lower → closer: right
                pair(0.5, 0.5, 1),  // same row: a tie, wrong
                pair(0.1, 0.9, 0),  // equal: not counted
            ],
        };
        let r = rule_whdr(std::slice::from_ref(&sample), DepthRule::LowerIsCloser, 0);
        assert_eq!(r.pairs, 4);
        assert!((r.whdr - 50.0).abs() < 1e-9, "{}", r.whdr);
        let many = Sample {
            image: "y.png".into(),
            pairs: (0..4000)
                .map(|k| pair(0.3, 0.6, if k % 3 == 0 { 1 } else { -1 }))
                .collect(),
        };
        let random = rule_whdr(std::slice::from_ref(&many), DepthRule::Random, 7);
        assert!((random.whdr - 50.0).abs() < 3.0, "{}", random.whdr);
        assert_eq!(
            random,
            rule_whdr(std::slice::from_ref(&many), DepthRule::Random, 7),
            "seeded"
        );
        // On these pairs A is always higher, so the rule says "A farther": right on a third.
        let rule = rule_whdr(std::slice::from_ref(&many), DepthRule::LowerIsCloser, 0);
        assert!((rule.whdr - 100.0 * 2666.0 / 4000.0).abs() < 0.05, "{}", rule.whdr);
    }
}
