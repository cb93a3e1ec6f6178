//! Splitting a run's inputs between workers (`--shard I/N`, `--shards N` with an array job).

use std::path::PathBuf;

/// Worker `index` of `count` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This worker, `0..count`.
    pub index: usize,
    /// How many workers share the inputs.
    pub count: usize,
}

/// A shard that cannot be: not `I/N`, not numbers, or `I ≥ N`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("shard {text:?}: {why}")]
pub struct ShardError {
    /// What was given.
    pub text: String,
    /// What is wrong with it.
    pub why: &'static str,
}

impl Shard {
    /// One worker does everything.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N`.
    pub fn parse(text: &str) -> Result<Shard, ShardError> {
        let error = |why| ShardError {
            text: text.to_string(),
            why,
        };
        let (i, n) = text.split_once('/').ok_or_else(|| error("not I/N"))?;
        let index: usize = i.trim().parse().map_err(|_| error("the index is not a number"))?;
        let count: usize = n.trim().parse().map_err(|_| error("the count is not a number"))?;
        Shard::new(index, count).map_err(|_| error("need 0 ≤ index < count"))
    }

    /// Worker `index` of `count`; needs `index < count`.
    pub fn new(index: usize, count: usize) -> Result<Shard, ShardError> {
        if count == 0 || index >= count {
            return Err(ShardError {
                text: format!("{index}/{count}"),
                why: "need 0 ≤ index < count",
            });
        }
        Ok(Shard { index, count })
    }
}

/// The inputs of one shard: every `count`-th input starting at `index`, in input order.
pub fn select_shard(inputs: &[PathBuf], shard: Shard) -> Vec<PathBuf> {
    inputs
        .iter()
        .enumerate()
        .filter(|(k, _)| k % shard.count == shard.index)
        .map(|(_, p)| p.clone())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition_the_inputs() {
        assert_eq!(Shard::parse("1/3"), Ok(Shard { index: 1, count: 3 }));
        for bad in ["3/3", "1", "a/2", "1/b", "0/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let inputs: Vec<PathBuf> = (0..7).map(|k| PathBuf::from(format!("{k}.mp4"))).collect();
        let mut all: Vec<PathBuf> = (0..3)
            .flat_map(|i| select_shard(&inputs, Shard { index: i, count: 3 }))
            .collect();
        all.sort();
        assert_eq!(all, inputs, "every input in exactly one shard");
    }
}
