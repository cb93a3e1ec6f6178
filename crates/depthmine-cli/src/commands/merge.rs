//! `depthmine merge`: shard folders → one dataset folder with one index and report.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_dataset::{merge_datasets, DatasetError, Layout, RunInfo};

use crate::report::write_report;

use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Dataset folders written by `depthmine mine` with the same options and model.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// The merged folder (created; may already hold some of the videos).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: &MergeArgs) -> Result<ExitStatus> {
    let outcome = merge_datasets(&args.inputs, &args.out).map_err(|e| match e {
        DatasetError::Io { .. } => anyhow::Error::from(e),
        other => CliError::bad_input(other.into()).into(),
    })?;
    let (manifests, summary) = (&outcome.manifests, &outcome.summary);
    let layout = Layout::new(&args.out);
    let tau = RunInfo::read(&layout)?.and_then(|r| r.threshold);
    write_report(&layout, manifests, tau)?;
    for bad in &outcome.refused {
        print_line(&format!("  refused, nothing of it copied: {bad}"))?;
    }
    print_line(&format!(
        "merged {} folders into {}: {} inputs ({} failed), {} images, {} pairs",
        args.inputs.len(),
        args.out.display(),
        summary.videos,
        summary.failed,
        summary.images,
        summary.point_pairs
    ))?;
    Ok(if outcome.refused.is_empty() {
        ExitStatus::Success
    } else {
        ExitStatus::SomeInputsFailed
    })
}
