//! `report.html`: counts per stage and per rejection reason, the score histogram with τ, time
//! per stage, a per-video table, the failures, and a gallery of kept frames with their pairs.
//! Written by `mine`, `merge` and `demo` from the folder's manifests.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use anyhow::{Context, Result};
use depthmine_dataset::manifest::{ImageRecord, StageTimings, VideoManifest, VideoStatus};
use depthmine_dataset::{read_npy_f32, write_atomically, Layout, PairRejection};
use depthmine_mine::pairs_svg;

const GALLERY: usize = 24;
/// The width a gallery image is shown at, CSS pixels.
const GALLERY_WIDTH_CSS: u32 = 280;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A relative path as a URL path: every byte but the unreserved ones and `/` percent-encoded
/// (video folders are named after input files, which may hold `#`, `?`, `%` or spaces).
fn url_path(path: &str) -> String {
    let mut url = String::with_capacity(path.len());
    for b in path.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            url.push(char::from(b));
        } else {
            let _ = write!(url, "%{b:02X}");
        }
    }
    url
}

fn add_timings(total: &mut StageTimings, t: &StageTimings) {
    total.shots += t.shots;
    total.decode += t.decode;
    total.screen += t.screen;
    total.features += t.features;
    total.matching += t.matching;
    total.two_view += t.two_view;
    total.scoring += t.scoring;
    total.writing += t.writing;
    total.total += t.total;
}

/// The folder's totals over its manifests.
#[derive(Default)]
struct Totals {
    frames: usize,
    shots: usize,
    planned: usize,
    reconstructed: usize,
    kept: usize,
    images: usize,
    pairs: usize,
    failed: usize,
    scores: Vec<f64>,
    rejections: BTreeMap<PairRejection, usize>,
    timings: StageTimings,
}

fn totals(manifests: &[VideoManifest]) -> Totals {
    let mut t = Totals::default();
    for m in manifests {
        let s = &m.stats;
        t.frames += s.frames_decoded;
        t.shots += s.shots.len();
        t.planned += s.pairs_planned;
        t.reconstructed += s.reconstructions;
        t.kept += s.kept;
        t.images += s.images;
        t.pairs += s.point_pairs;
        t.failed += usize::from(m.status == VideoStatus::Failed);
        t.scores.extend_from_slice(&s.scores);
        for (k, v) in &s.rejections {
            *t.rejections.entry(*k).or_insert(0) += v;
        }
        add_timings(&mut t.timings, &s.timings_ms);
    }
    t
}

const HEAD: &str = "<!doctype html><html><head><meta charset=\"utf-8\"><title>depthmine report</title><style>\
     body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse;margin:1em 0}\
     td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}td:first-child,th:first-child{text-align:left}\
     .g{display:flex;flex-wrap:wrap;gap:8px}.g figure{margin:0;font-size:12px;width:280px}.g svg{display:block}</style></head><body>";

/// Writes `report.html` (and its score histogram as `report/scores.png`).
pub fn write_report(layout: &Layout, manifests: &[VideoManifest], tau: Option<f64>) -> Result<()> {
    let t = totals(manifests);
    let mut html = String::from(HEAD);
    let relative = uses_relative_rule(manifests);
    // `--rank-by fused` records the keys it ranked by.
    let ranked = if manifests.iter().any(|m| !m.stats.relative_keys.is_empty()) {
        "QANet score and cross-reconstruction agreement (fused rank)"
    } else {
        "QANet score"
    };
    let filter = match (tau, relative) {
        (None, false) => "none (every reconstruction kept)".to_string(),
        (Some(t), false) => format!("QANet score ≥ τ = {t}"),
        (None, true) => format!("the top fraction of each video or shot by {ranked}"),
        (Some(t), true) => format!("QANet score ≥ τ = {t} and in the top fraction of its video or shot by {ranked}"),
    };
    let _ = write!(
        html,
        "<h1>depthmine report</h1><p>Filter: {filter}. Closer point of each pair red, farther blue.</p>"
    );
    counts_section(&mut html, manifests.len(), &t);
    scores_section(&mut html, layout, &t.scores, tau)?;
    if let Some(split) = agreement_split(manifests, tau) {
        agreement_table(&mut html, &split);
    }
    timings_section(&mut html, &t.timings);
    inputs_section(&mut html, manifests);
    gallery_section(&mut html, layout, manifests)?;
    html.push_str("</body></html>\n");
    write_atomically(&layout.report(), html.as_bytes())?;
    remove_old_thumbnails(layout);
    Ok(())
}

fn counts_section(html: &mut String, inputs: usize, t: &Totals) {
    html.push_str("<h2>Counts per stage</h2><table><tr><th>stage</th><th>count</th></tr>");
    for (name, v) in [
        ("inputs", inputs),
        ("inputs failed", t.failed),
        ("frames decoded", t.frames),
        ("shots", t.shots),
        ("frame pairs planned", t.planned),
        ("reconstructions", t.reconstructed),
        ("kept by the filter", t.kept),
        ("images written", t.images),
        ("relative-depth pairs", t.pairs),
    ] {
        let _ = write!(html, "<tr><td>{name}</td><td>{v}</td></tr>");
    }
    html.push_str(
        "</table><h2>Rejected pairs per reason</h2><table><tr><th>reason</th><th>code</th><th>pairs</th></tr>",
    );
    for (k, v) in &t.rejections {
        let _ = write!(
            html,
            "<tr><td>{}</td><td>{}</td><td>{v}</td></tr>",
            k.description(),
            k.code()
        );
    }
    if t.kept < t.reconstructed {
        let _ = write!(
            html,
            "<tr><td>not kept by the filter (QANet)</td><td></td><td>{}</td></tr>",
            t.reconstructed - t.kept
        );
    }
    html.push_str("</table>");
}

/// Mean cross-reconstruction agreement (no GT) and how many reconstructions it averages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanAgreement {
    pub mean: f64,
    pub count: usize,
}

/// The agreement of every reconstruction with a partner: all, and split into kept and not
/// kept when there is a rule (τ, a relative rule, or both).
pub struct AgreementSplit {
    pub all: MeanAgreement,
    /// [kept, not kept].
    pub at_tau: Option<[MeanAgreement; 2]>,
    /// Whether a relative rule (`--keep-top-fraction`) took part in the split.
    pub relative: bool,
}

/// Whether any video was mined under a relative keep rule.
fn uses_relative_rule(manifests: &[VideoManifest]) -> bool {
    manifests.iter().any(|m| !m.stats.relative_cutoffs.is_empty())
}

pub fn agreement_split(manifests: &[VideoManifest], tau: Option<f64>) -> Option<AgreementSplit> {
    let pairs: Vec<(bool, f64)> = manifests
        .iter()
        .flat_map(|m| {
            m.stats
                .agreement
                .iter()
                .take(m.stats.scores.len())
                .enumerate()
                .filter_map(move |(i, a)| a.map(|a| (m.stats.reconstruction_kept(i, tau), a)))
        })
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let mean = |keep: &dyn Fn(bool) -> bool| {
        let v: Vec<f64> = pairs.iter().filter(|p| keep(p.0)).map(|p| p.1).collect();
        MeanAgreement {
            mean: v.iter().sum::<f64>() / v.len().max(1) as f64,
            count: v.len(),
        }
    };
    let relative = uses_relative_rule(manifests);
    Some(AgreementSplit {
        all: mean(&|_| true),
        at_tau: (tau.is_some() || relative).then(|| [mean(&|k| k), mean(&|k| !k)]),
        relative,
    })
}

fn agreement_table(html: &mut String, split: &AgreementSplit) {
    html.push_str(
        "<h3>Cross-reconstruction agreement (no GT)</h3><p>Share of keypoint pairs whose depth order a \
         reconstruction shares with the other reconstructions of its frames.</p>\
         <table><tr><th>reconstructions with a partner</th><th>count</th><th>mean agreement</th></tr>",
    );
    let mut rows = vec![("all", split.all)];
    if let Some([above, below]) = split.at_tau {
        let (kept, not_kept) = if split.relative {
            ("kept (relative rule)", "not kept")
        } else {
            ("score ≥ τ", "score &lt; τ")
        };
        rows.push((kept, above));
        rows.push((not_kept, below));
    }
    for (name, m) in rows {
        let mean = if m.count > 0 {
            format!("{:.3}", m.mean)
        } else {
            "—".into()
        };
        let _ = write!(html, "<tr><td>{name}</td><td>{}</td><td>{mean}</td></tr>", m.count);
    }
    html.push_str("</table>");
}

fn scores_section(html: &mut String, layout: &Layout, scores: &[f64], tau: Option<f64>) -> Result<()> {
    html.push_str("<h2>QANet scores</h2>");
    if scores.is_empty() {
        html.push_str("<p>No reconstruction was scored.</p>");
        return Ok(());
    }
    let label = tau.map(|t| format!("τ = {t:.3}"));
    let chart = depthmine_plot::histogram_chart(
        "QANet scores of all reconstructions",
        "QANet score",
        scores,
        40,
        None,
        tau.zip(label.as_deref()),
    )
    .with_context(|| format!("{}: score histogram", layout.report().display()))?;
    write_atomically(&layout.path("report/scores.png"), &chart.png)?;
    html.push_str(&chart.svg);
    Ok(())
}

fn timings_section(html: &mut String, t: &StageTimings) {
    html.push_str("<h2>Time per stage</h2><table><tr><th>stage</th><th>seconds</th></tr>");
    for (name, v) in [
        ("decode (wall)", t.decode),
        ("shot detection and pair plan (wall)", t.shots),
        ("pre-screen before SIFT (CPU, summed)", t.screen),
        ("SIFT (CPU, summed over frames)", t.features),
        ("matching (CPU, summed over pairs)", t.matching),
        ("two-view geometry (CPU, summed)", t.two_view),
        ("QANet scoring (wall)", t.scoring),
        ("writing (wall)", t.writing),
        ("total (wall, summed over videos)", t.total),
    ] {
        let _ = write!(html, "<tr><td>{name}</td><td>{:.2}</td></tr>", v / 1e3);
    }
    html.push_str("</table>");
}

fn inputs_section(html: &mut String, manifests: &[VideoManifest]) {
    html.push_str("<h2>Inputs</h2><table><tr><th>input</th><th>status</th><th>frames</th><th>shots</th><th>pairs</th><th>reconstructed</th><th>kept</th><th>images</th><th>note</th></tr>");
    for m in manifests {
        let s = &m.stats;
        let mut note: Vec<&str> = m.reason.iter().map(String::as_str).collect();
        note.extend(m.warnings.iter().map(String::as_str));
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
            esc(&note.join("; "))
        );
    }
    html.push_str("</table>");
}

/// The best image of each video first, then the next best, and so on, up to [`GALLERY`].
fn gallery_images(manifests: &[VideoManifest]) -> Vec<&ImageRecord> {
    let mut per_video: Vec<Vec<&ImageRecord>> = manifests
        .iter()
        .map(|m| {
            let mut v: Vec<_> = m.images.iter().collect();
            v.sort_by(|a, b| b.score.total_cmp(&a.score).then(a.frame.cmp(&b.frame)));
            v
        })
        .collect();
    let mut gallery = Vec::new();
    for round in 0.. {
        let before = gallery.len();
        for v in &mut per_video {
            if let Some(r) = v.get(round) {
                gallery.push(*r);
                if gallery.len() == GALLERY {
                    return gallery;
                }
            }
        }
        if gallery.len() == before {
            break;
        }
    }
    gallery
}

/// Removes the gallery thumbnails (`report/*.jpg`) that reports of 0.6.0 and earlier wrote:
/// the report no longer shows them. Best effort: a file that cannot be removed stays, unused.
fn remove_old_thumbnails(layout: &Layout) {
    let Ok(entries) = std::fs::read_dir(layout.path("report")) else {
        return;
    };
    for path in entries.filter_map(|e| e.ok()).map(|e| e.path()) {
        if path.extension().is_some_and(|e| e == "jpg") {
            std::fs::remove_file(&path).ok();
        }
    }
}

/// The gallery: each image shown from the dataset itself with its pairs drawn over it in SVG
/// (no thumbnails to decode, draw and encode: that was ~5 % of mining a 5 s clip).
fn gallery_section(html: &mut String, layout: &Layout, manifests: &[VideoManifest]) -> Result<()> {
    html.push_str("<h2>Kept frames</h2><div class=\"g\">");
    for r in gallery_images(manifests) {
        // An image whose annotation cannot be read or drawn is left out (the dataset is what
        // counts), as is one whose file is gone or whose record has no size.
        if r.width == 0 || r.height == 0 || !layout.path(&r.image_path).is_file() {
            continue;
        }
        let Ok(ann) = read_npy_f32(&layout.path(&r.annotation_path)) else {
            continue;
        };
        let Ok(svg) = pairs_svg(
            &esc(&url_path(&r.image_path)),
            r.width,
            r.height,
            &ann,
            80,
            GALLERY_WIDTH_CSS,
        ) else {
            continue;
        };
        let _ = write!(
            html,
            "<figure>{svg}<figcaption>{} frame {} (with {}) score {:.3}, {} pairs</figcaption></figure>",
            esc(&r.video_id),
            r.frame,
            r.paired_frame,
            r.score,
            r.num_pairs
        );
    }
    html.push_str("</div>");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn url_paths_escape_what_a_url_reserves() {
        assert_eq!(
            url_path("images/clip-1_a.b~/000012.jpg"),
            "images/clip-1_a.b~/000012.jpg"
        );
        assert_eq!(url_path("images/my clip#2?%/x.jpg"), "images/my%20clip%232%3F%25/x.jpg");
        assert_eq!(url_path("images/é/x.jpg"), "images/%C3%A9/x.jpg");
    }
}
