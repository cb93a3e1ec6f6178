//! Drivers for depthmine's benchmarks (not part of the product): they write
//! the synthetic inputs that every compared tool reads, and run depthmine on
//! them, so the Python side (`bench/two_view/run.py`) can time OpenCV,
//! PoseLib and pycolmap on the very same correspondences.

mod features;
mod flow;
mod qanet_score;
mod scenes;

use std::path::PathBuf;

use anyhow::{bail, Context, Result};

fn usage() -> ! {
    eprintln!(
        "usage:\n  depthmine-bench make-example OUT.json\n  depthmine-bench make-scenes OUT.jsonl SEEDS_PER_CONFIG\n  \
         depthmine-bench run-depthmine SCENES.jsonl OUT.jsonl REPS [truncated-fit|no-refine]\n  depthmine-bench run-focal SCENES.jsonl FUNDAMENTALS.jsonl OUT.jsonl REPS [refine]\n  \
         depthmine-bench features BACKEND THREADS REPS IMAGE...\n  depthmine-bench matching THREADS REPS IMAGE1 IMAGE2\n  \
         depthmine-bench feature-hashes BACKEND THREADS IMAGE...\n  \
         depthmine-bench qanet-score SET.jsonl REPS CAP...\n  depthmine-bench flow REPS [width=N corners=N radius=N levels=N iterations=N distance=N] IMAGE_A IMAGE_B [...]"
    );
    std::process::exit(2)
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = |i: usize| -> PathBuf { PathBuf::from(args.get(i).cloned().unwrap_or_else(|| usage())) };
    let number = |i: usize| -> Result<usize> {
        args.get(i)
            .with_context(|| format!("argument {i} missing"))?
            .parse()
            .context("not a number")
    };
    match args.first().map(String::as_str) {
        Some("make-example") => scenes::make_example(&path(1)),
        Some("make-scenes") => scenes::make_scenes(&path(1), number(2)?),
        Some("run-depthmine") => scenes::run_depthmine(&path(1), &path(2), number(3)?, args.get(4).map(String::as_str)),
        Some("run-focal") => scenes::run_focal(
            &path(1),
            &path(2),
            &path(3),
            number(4)?,
            args.get(5).is_some_and(|a| a == "refine"),
        ),
        Some("features") => features::time_extraction(
            args.get(1).map(String::as_str).unwrap_or_else(|| usage()),
            number(2)?,
            number(3)?,
            &args[4..],
        ),
        Some("qanet-score") => qanet_score::run(&path(1), number(2)?, &args[3..]),
        Some("feature-hashes") => features::hashes(
            args.get(1).map(String::as_str).unwrap_or_else(|| usage()),
            number(2)?,
            &args[3..],
        ),
        Some("flow") => flow::run(number(1)?, &args[2..]),
        Some("matching") => features::time_matching(number(1)?, number(2)?, &path(3), &path(4)),
        Some(other) => bail!("unknown command {other}"),
        None => usage(),
    }
}
