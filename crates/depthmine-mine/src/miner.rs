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
}

impl<'a> Miner<'a> {
    /// A miner writing to `layout`.
    pub fn new(layout: Layout, options: &'a MineOptions, scorer: &'a Scorer, reconstructor: &'a Reconstructor) -> Self {
        Self {
            layout,
            options,
            scorer,
            reconstructor,
        }
    }
}
