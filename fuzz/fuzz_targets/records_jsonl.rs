//! Reconstruction records from another tool (`mine --reconstructions`): parsed records go
//! through QANet's cue extraction and scoring without panicking.
#![no_main]
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

fn model() -> &'static depthmine_qanet::LoadedModel {
    static MODEL: OnceLock<depthmine_qanet::LoadedModel> = OnceLock::new();
    MODEL
        .get_or_init(|| depthmine_qanet::shipped_model(&depthmine_qanet::default_device(false)).expect("shipped model"))
}

fuzz_target!(|data: &[u8]| {
    if let Ok(records) = depthmine_dataset::parse_records_jsonl(data) {
        let records: Vec<_> = records.into_iter().map(|(_, r)| r).collect();
        let scores = model().score_records(&records);
        assert_eq!(scores.len(), records.len());
    }
});
