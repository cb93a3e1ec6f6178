//! `depthmine qanet …`: QANet's data (training-set building; training and evaluation follow).

use clap::Subcommand;

pub mod build_set;

#[derive(Debug, Subcommand)]
pub enum QanetCommand {
    /// Reconstruct sampled frame pairs of RGB-D sequences with the real pipeline and score each against the depth maps.
    BuildSet(build_set::BuildSetArgs),
}

pub fn run(command: &QanetCommand) -> anyhow::Result<crate::exit::ExitStatus> {
    match command {
        QanetCommand::BuildSet(args) => build_set::run(args),
    }
}
