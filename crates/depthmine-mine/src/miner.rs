//! The miner: one value holding what every video of a run shares — the output folder, the
//! options, the QANet scorer and where reconstructions come from. [`Miner::run`] (in `run.rs`)
//! mines many inputs; [`Miner::mine_video`] (in `video_job.rs`) one.

use depthmine_dataset::Layout;

use crate::external::Reconstructor;
use crate::options::MineOptions;
use crate::scorer::Scorer;

/// What a mining run shares between its videos.
pub struct Miner<'a> {
    /// The dataset folder written to.
    pub layout: Layout,
    /// The run's options.
    pub options: &'a MineOptions,
    /// QANet.
    pub scorer: &'a Scorer,
    /// depthmine's own two-view step, or records made elsewhere.
    pub reconstructor: &'a Reconstructor,
    /// Also write each written image's reconstruction as a COLMAP text model in
    /// `reconstructions/<video_id>/<frame>/` (for a look in COLMAP's GUI). Default false. The
    /// dataset itself does not change, so this is not one of the options `run.json`
    /// fingerprints (a run may resume or merge with and without it).
    pub keep_reconstructions: bool,
    /// Also write every reconstruction (kept or not) as a QANet record line in
    /// `qanet-records/<video_id>.jsonl` (`record_sink.rs`). Default false; not fingerprinted,
    /// for the same reason.
    pub save_records: bool,
}

impl<'a> Miner<'a> {
    /// A miner writing to `layout`.
    pub fn new(layout: Layout, options: &'a MineOptions, scorer: &'a Scorer, reconstructor: &'a Reconstructor) -> Self {
        Self {
            layout,
            options,
            scorer,
            reconstructor,
            keep_reconstructions: false,
            save_records: false,
        }
    }

    /// The same miner, keeping (or not) each written image's COLMAP model.
    pub fn keeping_reconstructions(mut self, keep: bool) -> Self {
        self.keep_reconstructions = keep;
        self
    }

    /// The same miner, saving (or not) every reconstruction's QANet record.
    pub fn saving_records(mut self, save: bool) -> Self {
        self.save_records = save;
        self
    }
}
