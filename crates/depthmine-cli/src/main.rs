//! The `depthmine` command line: a thin layer that parses arguments into
//! settings and wires the library stages together; it owns printing,
//! progress and exit codes.

mod allocator;
mod commands;
mod exit;
mod matches_io;
mod output;
mod pair_matching;
mod report;
mod viz;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use exit::{CliError, ExitStatus};

#[derive(Debug, Parser)]
#[command(
    name = "depthmine",
    version,
    about = "Turn videos into single-image depth training data."
)]
struct Cli {
    /// Log only errors (no warnings); results and summaries still go to stdout (`> /dev/null` silences them).
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// More log output (-v info, -vv debug).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Two-view reconstruction from a matches file: F with an outlier-free inlier set, focal search, pose, points, cues.
    TwoView(commands::two_view::TwoViewArgs),
    /// SIFT features of two images, matched (ratio test, mutual check), written as a matches file.
    Match(commands::match_pair::MatchArgs),
    /// Match two images and reconstruct them: `match` + `two-view` in one call.
    Reconstruct(commands::reconstruct::ReconstructArgs),
    /// A synthetic RGB-D video (TUM layout) whose scenes provoke SfM failure modes.
    Synth(commands::synth::SynthArgs),
    /// Quality Assessment Network: training sets.
    #[command(subcommand)]
    Qanet(commands::qanet::QanetCommand),
    /// Mine videos (or image folders) into a YouTube3D-format relative-depth dataset.
    Mine(commands::mine::MineArgs),
    /// Write a mined dataset in another format: WebDataset tar shards, or the YouTube3D release's pickles.
    Export(commands::export::ExportArgs),
    /// Join dataset folders (the shards of one run) into one.
    Merge(commands::merge::MergeArgs),
    /// Draw one mined image's relative-depth pairs (closer red, farther blue).
    View(commands::view::ViewArgs),
    /// Single-image depth network: train, evaluate (WHDR), predict.
    #[command(subcommand)]
    Depth(commands::depth::DepthCommand),
    /// Mine a bundled synthetic clip into ./depthmine-demo and print where the report is.
    Demo(commands::demo::DemoArgs),
}

fn init_logging(quiet: bool, verbose: u8) {
    let level = match (quiet, verbose) {
        (true, _) => "error",
        (false, 0) => "warn",
        (false, 1) => "info",
        _ => "debug",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_env("DEPTHMINE_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .init();
}

fn main() -> ExitCode {
    allocator::tune();
    let cli = Cli::parse();
    init_logging(cli.quiet, cli.verbose);
    let result = match &cli.command {
        Command::TwoView(args) => commands::two_view::run(args),
        Command::Match(args) => commands::match_pair::run(args),
        Command::Reconstruct(args) => commands::reconstruct::run(args),
        Command::Synth(args) => commands::synth::run(args),
        Command::Qanet(command) => commands::qanet::run(command),
        Command::Mine(args) => commands::mine::run(args),
        Command::Export(args) => commands::export::run(args),
        Command::Merge(args) => commands::merge::run(args),
        Command::View(args) => commands::view::run(args),
        Command::Demo(args) => commands::demo::run(args),
        Command::Depth(command) => commands::depth::run(command),
    };
    match result {
        Ok(ExitStatus::Success) => ExitCode::SUCCESS,
        Ok(ExitStatus::SomeInputsFailed) => ExitCode::from(CliError::SOME_INPUTS_FAILED),
        Err(err) => {
            let code = err.downcast_ref::<CliError>().map_or(1, |e| e.code);
            eprintln!("error: {err:#}");
            ExitCode::from(code)
        }
    }
}
