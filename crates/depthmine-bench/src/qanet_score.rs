//! QANet scoring speed and AUC against the number of points each record is scored with
//! (`depthmine-bench qanet-score SET.jsonl REPS CAP...`; one JSON line per cap). Run with
//! RAYON_NUM_THREADS=1 for one core.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use depthmine_dataset::ReconstructionRecord;
use depthmine_qanet::{default_device, evaluate_ranking, shipped_model};

pub fn run(set: &Path, reps: usize, caps: &[String]) -> Result<()> {
    let text = std::fs::read_to_string(set).with_context(|| format!("cannot read {}", set.display()))?;
    let records: Vec<ReconstructionRecord> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(serde_json::from_str)
        .collect::<Result<_, _>>()
        .context("bad record")?;
    let records: Vec<ReconstructionRecord> = records.into_iter().filter(|r| r.gt_quality.is_some()).collect();
    let quality: Vec<f64> = records.iter().filter_map(|r| r.gt_quality.map(|q| q.mean)).collect();
    let device = default_device(false);
    let model = shipped_model(&device)?;
    let mean_points = records.iter().map(|r| r.points.len()).sum::<usize>() as f64 / records.len().max(1) as f64;
    for cap in caps {
        let cap: usize = cap.parse().context("cap is not a number")?;
        let mut times = Vec::new();
        let mut scores = Vec::new();
        for _ in 0..reps.max(1) {
            let t = Instant::now();
            scores = model.score_records_capped(&records, cap);
            times.push(t.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let secs = times[times.len() / 2];
        let auc = evaluate_ranking(&scores, &quality).auc;
        println!(
            "{}",
            serde_json::json!({"path": "cpu", "cap": cap, "records": records.len(), "mean_points": mean_points,
                "seconds": secs, "records_per_s": records.len() as f64 / secs, "auc": auc})
        );
    }
    // The burn network (flex backend) on the same records, all points up to the model's cap.
    let mut times = Vec::new();
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let _ = model.score_records_burn(&records, &device);
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let secs = times[times.len() / 2];
    println!(
        "{}",
        serde_json::json!({"path": "burn", "cap": depthmine_qanet::MAX_POINTS, "seconds": secs,
            "records_per_s": records.len() as f64 / secs})
    );
    Ok(())
}
