//! `depthmine qanet …`: QANet's data and the rankings it is measured against (the network follows).

use clap::Subcommand;

pub mod baselines;
pub mod build_set;

#[derive(Debug, Subcommand)]
pub enum QanetCommand {
    /// Reconstruct sampled frame pairs of RGB-D sequences with the real pipeline and score each against the depth maps.
    BuildSet(build_set::BuildSetArgs),
    /// AUC of the hand-made rankings (reprojection error, inlier count, triangulation angle, focal observability) on a set.
    Baselines(baselines::BaselinesArgs),
}

pub fn run(command: &QanetCommand) -> anyhow::Result<crate::exit::ExitStatus> {
    match command {
        QanetCommand::BuildSet(args) => build_set::run(args),
        QanetCommand::Baselines(args) => baselines::run(args),
    }
}
