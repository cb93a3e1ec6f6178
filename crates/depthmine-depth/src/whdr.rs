//! WHDR, the weighted human disagreement rate (Chen et al. 2016): the share of ordinal pairs
//! (r ≠ 0) whose predicted order disagrees with the label (threshold 0, as for DIW; an exact
//! tie counts as a disagreement). Pairs labelled equal are not counted (DIW has none).

use serde::Serialize;

use crate::data::PointPair;
use crate::loss::pixel;

/// WHDR of a set of ordinal pairs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct WhdrReport {
    /// In %.
    pub whdr: f64,
    /// Ordinal pairs counted.
    pub pairs: usize,
}

impl WhdrReport {
    /// Pools reports of several images (weighted by their pair counts).
    pub fn merge(reports: &[WhdrReport]) -> WhdrReport {
        let pairs: usize = reports.iter().map(|r| r.pairs).sum();
        let wrong: f64 = reports.iter().map(|r| r.whdr / 100.0 * r.pairs as f64).sum();
        WhdrReport {
            whdr: if pairs > 0 {
                100.0 * wrong / pairs as f64
            } else {
                f64::NAN
            },
            pairs,
        }
    }
}

/// WHDR of a predicted depth map (`width × height`, row-major, larger = farther) on `pairs`.
pub fn whdr(depth: &[f32], width: usize, height: usize, pairs: &[PointPair]) -> WhdrReport {
    let at = |y: f32, x: f32| depth[pixel(y, height) * width + pixel(x, width)];
    whdr_of(pairs, |p| {
        let d = at(p.y_a, p.x_a) - at(p.y_b, p.x_b);
        if d > 0.0 {
            1
        } else if d < 0.0 {
            -1
        } else {
            0
        }
    })
}

/// WHDR of the relations `predict` gives (+1 A farther, −1 closer, 0 a tie) on the ordinal
/// pairs among `pairs`: the one counting rule of the network and the trivial rules.
pub(crate) fn whdr_of<'a>(
    pairs: impl IntoIterator<Item = &'a PointPair>,
    mut predict: impl FnMut(&PointPair) -> i8,
) -> WhdrReport {
    let (mut wrong, mut counted) = (0usize, 0usize);
    for p in pairs.into_iter().filter(|p| p.relation != 0) {
        counted += 1;
        wrong += usize::from(predict(p) != p.relation);
    }
    WhdrReport {
        whdr: if counted > 0 {
            100.0 * wrong as f64 / counted as f64
        } else {
            f64::NAN
        },
        pairs: counted,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(ya: f32, xa: f32, yb: f32, xb: f32, relation: i8) -> PointPair {
        PointPair {
            y_a: ya,
            x_a: xa,
            y_b: yb,
            x_b: xb,
            relation,
        }
    }

    #[test]
    fn hand_computed_whdr() {
        // 2×2 map: top row near (1, 2), bottom row far (5, 6).
        let depth = [1.0, 2.0, 5.0, 6.0];
        let c = |i: usize| (i as f32 + 0.5) / 2.0;
        let pairs = [
            pair(c(1), c(0), c(0), c(0), 1),  // bottom farther than top: right
            pair(c(0), c(0), c(1), c(1), 1),  // top farther than bottom: wrong
            pair(c(0), c(1), c(0), c(0), -1), // 2 closer than 1: wrong
            pair(c(1), c(1), c(1), c(0), 1),  // 6 farther than 5: right
            pair(c(0), c(0), c(0), c(0), 1),  // a tie: wrong
            pair(c(0), c(0), c(1), c(1), 0),  // equal label: not counted
        ];
        let r = whdr(&depth, 2, 2, &pairs);
        assert_eq!(r.pairs, 5);
        assert!((r.whdr - 60.0).abs() < 1e-12, "{}", r.whdr);
        let merged = WhdrReport::merge(&[r, WhdrReport { whdr: 0.0, pairs: 5 }]);
        assert_eq!((merged.whdr, merged.pairs), (30.0, 10));
    }
}
