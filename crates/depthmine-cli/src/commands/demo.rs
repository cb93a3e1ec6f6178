//! `depthmine demo`: renders a few short synthetic clips with `depthmine synth`'s generator
//! (no download, nothing bundled but code) and mines them as image folders into one dataset
//! folder with its report: the whole product in one command.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use depthmine_mine::MineOptions;
use depthmine_synth::{write_sequence, Scenario, SynthOptions};

use crate::commands::mine::{print_summary, run_miner, RunSettings};
use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder: the clips go to OUT/clips, the dataset and report.html to OUT.
    #[arg(long, default_value = "depthmine-demo")]
    pub out: PathBuf,
    /// Frames per clip.
    #[arg(long, default_value_t = 60)]
    pub frames: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    pub no_progress: bool,
}

/// A general camera motion, a forward walk, and a scene with moving objects (what QANet filters).
const CLIPS: [(&str, Scenario, u64); 3] = [
    ("general", Scenario::General, 11),
    ("forward", Scenario::Forward, 12),
    ("moving_objects", Scenario::MovingObjects, 13),
];

pub fn run(args: &DemoArgs) -> Result<ExitStatus> {
    let t = Instant::now();
    let clips = args.out.join("clips");
    let mut inputs = Vec::new();
    for (name, scenario, seed) in CLIPS {
        let dir = clips.join(name);
        if !dir.join("rgb").is_dir() {
            let options = SynthOptions {
                seed,
                frames: args.frames,
                width: 480,
                height: 360,
                scenario: Some(scenario),
                ..Default::default()
            };
            write_sequence(&dir, &options, &[]).map_err(|e| CliError::bad_input(e.into()))?;
        }
        inputs.push(dir);
    }
    print_line(&format!(
        "rendered {} synthetic clips ({} frames each) in {}",
        inputs.len(),
        args.frames,
        clips.display()
    ))?;
    let backend = depthmine_features::Backend::default_available()
        .ok_or_else(|| anyhow::anyhow!("this build has no SIFT backend"))?;
    let options = MineOptions::new(backend);
    let summary = run_miner(
        &inputs,
        &args.out,
        &options,
        &depthmine_mine::Reconstructor::TwoView,
        RunSettings {
            jobs: args.jobs,
            progress: !args.no_progress,
            ..RunSettings::default()
        },
    )?;
    print_summary(&summary, &args.out)?;
    print_line(&format!(
        "demo done in {:.0} s; open {}",
        t.elapsed().as_secs_f64(),
        args.out.join("report.html").display()
    ))?;
    Ok(ExitStatus::Success)
}
