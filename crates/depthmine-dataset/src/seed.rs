//! Seed derivation: every seeded stage of the miner derives its own seed from the run's
//! `--seed` here, so a run is reproducible and no two stages share a random stream by accident.
//!
//! The formulas are frozen: changing one changes every mined dataset (and then the version must
//! change, so an old folder is not resumed with new data).

use crate::hash::salt;

/// The golden-ratio increment of SplitMix64.
const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;
/// A second odd constant (Marsaglia's xorshift multiplier), so pair seeds differ from frame seeds.
const PAIR_MULTIPLIER: u64 = 0x2545_f491_4f6c_dd1d;

/// The seed of one input, from its file name, not its folder: the same clip samples the same
/// pairs wherever it is stored.
pub fn video_seed(run_seed: u64, file_name: &str) -> u64 {
    run_seed ^ salt(file_name)
}

/// The seed of item `index` of a sequence of seeded items (frames, shots): `seed` mixed
/// with the index by the golden-ratio increment.
pub fn indexed(seed: u64, index: u64) -> u64 {
    seed ^ index.wrapping_mul(GOLDEN)
}

/// The seed of the pair plan of the shot starting at `shot_start`.
pub fn shot_seed(video_seed: u64, shot_start: usize) -> u64 {
    indexed(video_seed, shot_start as u64)
}

/// The seed of the two-view RANSAC of frames `first` and `second`.
pub fn pair_seed(video_seed: u64, first: usize, second: usize) -> u64 {
    video_seed ^ (first as u64).wrapping_mul(PAIR_MULTIPLIER) ^ second as u64
}

/// The seed of the relative-depth sampling of frame `frame`.
pub fn frame_seed(video_seed: u64, frame: usize) -> u64 {
    video_seed ^ (frame as u64).wrapping_mul(GOLDEN).rotate_left(17)
}

/// The seed of the frame-pair sampling of one RGB-D sequence in a QANet training set, from its
/// name. FNV-1a, not SHA-256 as [`video_seed`]: the shipped model's training sets were drawn
/// with it, and `scripts/train-default-qanet.sh` must reproduce them.
pub fn sequence_seed(run_seed: u64, sequence: &str) -> u64 {
    let fnv = sequence.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x1000_0000_01b3)
    });
    run_seed ^ fnv
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_get_different_seeds_and_the_formulas_do_not_drift() {
        let v = video_seed(0, "clip.mp4");
        assert_eq!(v, salt("clip.mp4"));
        let seeds = [
            shot_seed(v, 3),
            pair_seed(v, 3, 7),
            frame_seed(v, 3),
            sequence_seed(v, "x"),
        ];
        for (i, a) in seeds.iter().enumerate() {
            for b in &seeds[i + 1..] {
                assert_ne!(a, b);
            }
        }
        // Frozen values: a change here changes every mined dataset.
        assert_eq!(shot_seed(1, 2), 1 ^ 2u64.wrapping_mul(GOLDEN));
        assert_eq!(pair_seed(0, 1, 2), PAIR_MULTIPLIER ^ 2);
        assert_eq!(frame_seed(0, 1), GOLDEN.rotate_left(17));
        assert_ne!(sequence_seed(0, "a"), sequence_seed(0, "b"));
        assert_eq!(sequence_seed(0, ""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(
            sequence_seed(0, "a"),
            (0xcbf2_9ce4_8422_2325u64 ^ 0x61).wrapping_mul(0x1000_0000_01b3)
        );
    }
}
