//! `depthmine export`: a mined dataset in another tool's format (WebDataset shards, or the
//! YouTube3D release's pickled annotations).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use depthmine_export::{export_webdataset, export_youtube3d_pkl, ExportError, WebDatasetOptions};

use crate::exit::{CliError, ExitStatus};
use crate::output::print_line;

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("format").required(true).multiple(true)))]
pub struct ExportArgs {
    /// The dataset folder (`depthmine mine`'s output: index.csv, images/, annotations/).
    pub dataset: PathBuf,
    /// Write WebDataset tar shards (`<key>.jpg`, `<key>.npy`, `<key>.json`) into this new folder.
    #[arg(long, value_name = "OUT", group = "format")]
    pub webdataset: Option<PathBuf>,
    /// Images per shard.
    #[arg(long, default_value_t = WebDatasetOptions::default().samples_per_shard, requires = "webdataset")]
    pub samples_per_shard: usize,
    /// Write the YouTube3D release's format into this new folder: images, annotations as
    /// protocol-2 pickles (`.pkl`, what its loader's `pickle.load` reads), index.csv.
    #[arg(long, value_name = "OUT", group = "format")]
    pub youtube3d_pkl: Option<PathBuf>,
}

fn classify(e: ExportError) -> anyhow::Error {
    match e {
        ExportError::Io { .. } => e.into(),
        other => CliError::bad_input(other.into()).into(),
    }
}

pub fn run(args: &ExportArgs) -> Result<ExitStatus> {
    if let Some(out) = &args.webdataset {
        let options = WebDatasetOptions {
            samples_per_shard: args.samples_per_shard,
        };
        let s = export_webdataset(&args.dataset, out, &options).map_err(classify)?;
        print_line(&format!(
            "{} images in {} WebDataset shards -> {}",
            s.samples,
            s.shards.len(),
            out.display()
        ))?;
    }
    if let Some(out) = &args.youtube3d_pkl {
        let s = export_youtube3d_pkl(&args.dataset, out).map_err(classify)?;
        print_line(&format!(
            "{} images with pickled annotations -> {}",
            s.samples,
            s.index.display()
        ))?;
    }
    Ok(ExitStatus::Success)
}
