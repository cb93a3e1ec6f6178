//! `depthmine qanet …`: training sets, training, evaluation and the hand-made rankings.

use clap::Subcommand;

pub mod ablate;
pub mod baselines;
pub mod build_set;
pub mod calibrate;
pub mod consistency;
pub mod eval;
pub mod score;
pub mod threshold;
pub mod train;

#[derive(Debug, Subcommand)]
pub enum QanetCommand {
    /// Reconstruct sampled frame pairs of RGB-D sequences with the real pipeline and score each against the depth maps.
    BuildSet(build_set::BuildSetArgs),
    /// AUC of the hand-made rankings (reprojection error, inlier count, triangulation angle, focal observability) on a set.
    Baselines(baselines::BaselinesArgs),
    /// Train QANet with the pairwise ranking loss (split by sequence; best validation epoch kept).
    Train(train::TrainArgs),
    /// A model's quality-ranking AUC beside the upper bound, random and the hand-made rankings.
    Eval(eval::EvalArgs),
    /// Add QANet's score to every record of a set.
    Score(score::ScoreArgs),
    /// Retrain without each cue (−2D, −Sam, −Ang, −Focal, −RepErr) and print the paper's Table 3 with our numbers.
    Ablate(ablate::AblateArgs),
    /// Each reconstruction's agreement with the other reconstructions of its frames (no GT), and how well it predicts GT quality.
    Consistency(consistency::ConsistencyArgs),
    /// Score → expected GT quality by isotonic regression on one set, judged on another (and the τ a target quality gives).
    Calibrate(calibrate::CalibrateArgs),
    /// The mining threshold τ for a model: the lowest score whose kept reconstructions reach a mean GT quality on validation data.
    Threshold(threshold::ThresholdArgs),
}

pub fn run(command: &QanetCommand) -> anyhow::Result<crate::exit::ExitStatus> {
    match command {
        QanetCommand::BuildSet(args) => build_set::run(args),
        QanetCommand::Baselines(args) => baselines::run(args),
        QanetCommand::Train(args) => train::run(args),
        QanetCommand::Eval(args) => eval::run(args),
        QanetCommand::Score(args) => score::run(args),
        QanetCommand::Threshold(args) => threshold::run(args),
        QanetCommand::Ablate(args) => ablate::run(args),
        QanetCommand::Consistency(args) => consistency::run(args),
        QanetCommand::Calibrate(args) => calibrate::run(args),
    }
}
