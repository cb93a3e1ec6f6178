//! `report.html`: counts per stage and per rejection reason, the score histogram with τ, time
//! per stage, a per-video table, the failures, and a gallery of kept frames with their pairs.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::dataset::Layout;
use crate::draw::draw_pairs;
use crate::error::MineError;
use crate::manifest::{StageTimings, VideoManifest, VideoStatus};
use depthmine_dataset::read_npy_f32;
use depthmine_dataset::write_atomically;

const GALLERY: usize = 24;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn add_timings(total: &mut StageTimings, t: &StageTimings) {
    total.shots += t.shots;
    total.decode += t.decode;
    total.features += t.features;
    total.matching += t.matching;
    total.two_view += t.two_view;
    total.scoring += t.scoring;
    total.writing += t.writing;
    total.total += t.total;
}

/// Writes `report.html` (and its gallery images under `report/`).
pub fn write_report(layout: &Layout, manifests: &[VideoManifest], tau: Option<f64>) -> Result<(), MineError> {
    let mut rejections: BTreeMap<String, usize> = BTreeMap::new();
    let mut t = StageTimings::default();
    let mut scores = Vec::new();
    let (mut frames, mut shots, mut planned, mut recon, mut kept, mut images, mut pairs, mut failed) =
        (0, 0, 0, 0, 0, 0, 0, 0);
    for m in manifests {
        let s = &m.stats;
        frames += s.frames_decoded;
        shots += s.shots.len();
        planned += s.pairs_planned;
        recon += s.reconstructions;
        kept += s.kept;
        images += s.images;
        pairs += s.point_pairs;
        failed += usize::from(m.status == VideoStatus::Failed);
        scores.extend_from_slice(&s.scores);
        for (k, v) in &s.rejections {
            *rejections.entry(k.clone()).or_insert(0) += v;
        }
        add_timings(&mut t, &s.timings_ms);
    }
    let mut html = String::from(
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>depthmine report</title><style>\
         body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse;margin:1em 0}\
         td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}td:first-child,th:first-child{text-align:left}\
         .g{display:flex;flex-wrap:wrap;gap:8px}.g figure{margin:0;font-size:12px}.g img{max-width:280px}</style></head><body>",
    );
    let _ = write!(
        html,
        "<h1>depthmine report</h1><p>Filter: {}. Closer point of each pair red, farther blue.</p>",
        tau.map_or("none (every reconstruction kept)".to_string(), |t| format!(
            "QANet score ≥ τ = {t}"
        ))
    );
    html.push_str("<h2>Counts per stage</h2><table><tr><th>stage</th><th>count</th></tr>");
    for (name, v) in [
        ("inputs", manifests.len()),
        ("inputs failed", failed),
        ("frames decoded", frames),
        ("shots", shots),
        ("frame pairs planned", planned),
        ("reconstructions", recon),
        ("kept by the filter", kept),
        ("images written", images),
        ("relative-depth pairs", pairs),
    ] {
        let _ = write!(html, "<tr><td>{name}</td><td>{v}</td></tr>");
    }
    html.push_str("</table><h2>Rejected pairs per reason</h2><table><tr><th>reason</th><th>pairs</th></tr>");
    for (k, v) in &rejections {
        let _ = write!(html, "<tr><td>{}</td><td>{v}</td></tr>", esc(k));
    }
    if kept < recon {
        let _ = write!(html, "<tr><td>below τ (QANet)</td><td>{}</td></tr>", recon - kept);
    }
    html.push_str("</table><h2>QANet scores</h2>");
    if scores.is_empty() {
        html.push_str("<p>No reconstruction was scored.</p>");
    } else {
        let label = tau.map(|t| format!("τ = {t:.3}"));
        let chart = depthmine_plot::histogram_chart(
            "QANet scores of all reconstructions",
            "QANet score",
            &scores,
            40,
            None,
            tau.zip(label.as_deref()),
        )
        .map_err(|e| MineError::Format {
            path: layout.report(),
            message: e.to_string(),
        })?;
        write_atomically(&layout.path("report/scores.png"), &chart.png)?;
        html.push_str(&chart.svg);
    }
    html.push_str("<h2>Time per stage</h2><table><tr><th>stage</th><th>seconds</th></tr>");
    for (name, v) in [
        ("pass 1: decode + shots (wall)", t.shots),
        ("pass 2: decode (wall)", t.decode),
        ("SIFT (CPU, summed over frames)", t.features),
        ("matching (CPU, summed over pairs)", t.matching),
        ("two-view geometry (CPU, summed)", t.two_view),
        ("QANet scoring (wall)", t.scoring),
        ("writing (wall)", t.writing),
        ("total (wall, summed over videos)", t.total),
    ] {
        let _ = write!(html, "<tr><td>{name}</td><td>{:.2}</td></tr>", v / 1e3);
    }
    html.push_str("</table><h2>Inputs</h2><table><tr><th>input</th><th>status</th><th>frames</th><th>shots</th><th>pairs</th><th>reconstructed</th><th>kept</th><th>images</th><th>note</th></tr>");
    for m in manifests {
        let s = &m.stats;
        let _ = write!(
            html,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td style=\"text-align:left\">{}</td></tr>",
            esc(&m.input),
            if m.status == VideoStatus::Done { "done" } else { "failed" },
            s.frames_decoded,
            s.shots.len(),
            s.pairs_planned,
            s.reconstructions,
            s.kept,
            s.images,
            esc(m.reason.as_deref().unwrap_or(""))
        );
    }
    html.push_str("</table><h2>Kept frames</h2><div class=\"g\">");
    // The best image of each video first, then the next best, and so on.
    let mut per_video: Vec<Vec<&crate::manifest::ImageRecord>> = manifests
        .iter()
        .map(|m| {
            let mut v: Vec<_> = m.images.iter().collect();
            v.sort_by(|a, b| b.score.total_cmp(&a.score).then(a.frame.cmp(&b.frame)));
            v
        })
        .collect();
    let mut gallery = Vec::new();
    'outer: for round in 0.. {
        let mut any = false;
        for v in &mut per_video {
            if let Some(r) = v.get(round) {
                any = true;
                gallery.push(*r);
                if gallery.len() == GALLERY {
                    break 'outer;
                }
            }
        }
        if !any {
            break;
        }
    }
    for r in gallery {
        let rel = format!("report/{}_{:06}.jpg", r.video_id, r.frame);
        if let (Ok(img), Ok(ann)) = (
            image::open(layout.path(&r.image_path)),
            read_npy_f32(&layout.path(&r.annotation_path)),
        ) {
            if let Ok(drawn) = draw_pairs(&img.to_rgb8(), &ann, 80) {
                let mut bytes = Vec::new();
                let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 85);
                if drawn.write_with_encoder(enc).is_ok() {
                    write_atomically(&layout.path(&rel), &bytes)?;
                    let _ = write!(
                        html,
                        "<figure><img src=\"{}\"><figcaption>{} frame {} (with {}) score {:.3}, {} pairs</figcaption></figure>",
                        esc(&rel),
                        esc(&r.video_id),
                        r.frame,
                        r.paired_frame,
                        r.score,
                        r.num_pairs
                    );
                }
            }
        }
    }
    html.push_str("</div></body></html>\n");
    Ok(write_atomically(&layout.report(), html.as_bytes())?)
}
