//! Synthetic two-view scenes for the benchmark, and depthmine's runs on them.

use std::io::{BufRead, BufWriter, Write};
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use depthmine_geometry::synthetic::{Motion, SceneOptions, SyntheticScene};
use depthmine_geometry::{
    reconstruct_from_fundamental, reconstruct_two_view, ImageSize, Match, MatchesFile, Reconstruction, TwoViewOptions,
};
use serde::{Deserialize, Serialize};

/// One benchmark input with its ground truth.
#[derive(Debug, Serialize, Deserialize)]
pub struct SceneRecord {
    pub id: String,
    pub motion: String,
    pub num_matches: usize,
    pub outlier_ratio: f64,
    pub noise_px: f64,
    pub hfov_deg: f64,
    pub width: u32,
    pub height: u32,
    pub focal_px: f64,
    pub rotation: [[f64; 3]; 3],
    pub translation: [f64; 3],
    pub matches: Vec<[f64; 4]>,
    pub is_outlier: Vec<bool>,
}

/// One method's answer on one scene.
#[derive(Debug, Serialize, Deserialize)]
pub struct ResultRecord {
    pub id: String,
    pub ok: bool,
    /// Median over repetitions, ms.
    pub time_ms: f64,
    pub inliers: Vec<usize>,
    pub rotation: Option<[[f64; 3]; 3]>,
    pub translation: Option<[f64; 3]>,
    pub focal_px: Option<f64>,
    pub focal_observable: Option<bool>,
}

/// An F (and its inliers) from another estimator, for `run-focal`.
#[derive(Debug, Deserialize)]
pub struct FundamentalRecord {
    pub id: String,
    pub fundamental: Option<[[f64; 3]; 3]>,
    pub inliers: Vec<usize>,
}

fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn record_of(scene: &SyntheticScene, id: String) -> SceneRecord {
    let o = &scene.options;
    let t = scene.cam2_from_cam1.translation;
    SceneRecord {
        id,
        motion: o.motion.name().to_string(),
        num_matches: scene.matches.len(),
        outlier_ratio: o.outlier_ratio,
        noise_px: o.noise_px,
        hfov_deg: o.hfov_deg,
        width: o.size.width,
        height: o.size.height,
        focal_px: scene.focal_px,
        rotation: rows(&scene.cam2_from_cam1.rotation),
        translation: [t.x, t.y, t.z],
        matches: MatchesFile::from_matches(o.size, &scene.matches).matches,
        is_outlier: scene.is_outlier.clone(),
    }
}

/// The bundled example of `depthmine two-view`: general motion, 0.5 px noise, 20 % outliers.
pub fn make_example(out: &Path) -> Result<()> {
    let scene = SyntheticScene::generate(SceneOptions {
        num_matches: 400,
        noise_px: 0.5,
        outlier_ratio: 0.2,
        hfov_deg: 60.0,
        seed: 2019,
        ..Default::default()
    });
    let file = MatchesFile::from_matches(scene.options.size, &scene.matches);
    // Two decimals (a hundredth of a pixel) keep the file small and readable.
    let rounded = MatchesFile {
        matches: file
            .matches
            .iter()
            .map(|m| m.map(|v| (v * 100.0).round() / 100.0))
            .collect(),
        ..file
    };
    std::fs::write(out, rounded.to_json() + "\n").with_context(|| format!("cannot write {}", out.display()))?;
    eprintln!(
        "wrote {} ({} matches; true focal {:.2} px)",
        out.display(),
        rounded.matches.len(),
        scene.focal_px
    );
    Ok(())
}

/// The benchmark grid: motions × match counts × outlier ratios × noise levels × seeds, FOV 30°–100°.
pub fn make_scenes(out: &Path, seeds_per_config: usize) -> Result<()> {
    let mut w = BufWriter::new(std::fs::File::create(out).with_context(|| format!("cannot create {}", out.display()))?);
    let mut count = 0u64;
    for motion in Motion::ALL {
        for num_matches in [200usize, 1000, 2000] {
            for outlier_ratio in [0.0, 0.3, 0.5] {
                for noise_px in [0.0, 0.5, 1.0] {
                    for k in 0..seeds_per_config {
                        let seed = 10_000 + count;
                        let hfov_deg = 30.0 + 70.0 * ((seed * 7919) % 1000) as f64 / 999.0;
                        let scene = SyntheticScene::generate(SceneOptions {
                            num_matches,
                            outlier_ratio,
                            noise_px,
                            hfov_deg,
                            motion,
                            seed,
                            ..Default::default()
                        });
                        let id = format!("{}-{num_matches}-{outlier_ratio}-{noise_px}-{k}", motion.name());
                        serde_json::to_writer(&mut w, &record_of(&scene, id))?;
                        w.write_all(b"\n")?;
                        count += 1;
                    }
                }
            }
        }
    }
    w.flush()?;
    eprintln!("wrote {count} scenes to {}", out.display());
    Ok(())
}

fn read_jsonl<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<Vec<T>> {
    let f = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    std::io::BufReader::new(f)
        .lines()
        .enumerate()
        .map(|(n, line)| {
            let line = line?;
            serde_json::from_str(&line).with_context(|| format!("{}:{}", path.display(), n + 1))
        })
        .collect()
}

fn matches_of(s: &SceneRecord) -> Vec<Match> {
    s.matches.iter().map(|m| Match::new(m[0], m[1], m[2], m[3])).collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn result_of(id: &str, times: Vec<f64>, r: Option<Reconstruction>) -> ResultRecord {
    let time_ms = median(times);
    match r {
        Some(r) => {
            let t = r.cam2_from_cam1.translation;
            ResultRecord {
                id: id.to_string(),
                ok: true,
                time_ms,
                inliers: r.inliers.clone(),
                rotation: Some(rows(&r.cam2_from_cam1.rotation)),
                translation: Some([t.x, t.y, t.z]),
                focal_px: Some(r.focal_px),
                focal_observable: Some(r.focal_observability.observable),
            }
        }
        None => ResultRecord {
            id: id.to_string(),
            ok: false,
            time_ms,
            inliers: vec![],
            rotation: None,
            translation: None,
            focal_px: None,
            focal_observable: None,
        },
    }
}

fn write_results(out: &Path, results: &[ResultRecord]) -> Result<()> {
    let mut w = BufWriter::new(std::fs::File::create(out).with_context(|| format!("cannot create {}", out.display()))?);
    for r in results {
        serde_json::to_writer(&mut w, r)?;
        w.write_all(b"\n")?;
    }
    w.flush()?;
    Ok(())
}

/// depthmine's whole two-view step (F + focal search + refinement + triangulation) on every
/// scene, `reps` times, one thread. Ablation rows: `truncated-fit` turns the graded final F
/// fit off (the fixed point's F, as before it existed), `no-refine` the (f, R, t) refinement.
pub fn run_depthmine(scenes: &Path, out: &Path, reps: usize, variant: Option<&str>) -> Result<()> {
    let scenes: Vec<SceneRecord> = read_jsonl(scenes)?;
    let mut opts = TwoViewOptions::default();
    match variant {
        None => {}
        Some("truncated-fit") => opts.fundamental.final_band = 0.0,
        Some("no-refine") => opts.refinement.enabled = false,
        Some(other) => anyhow::bail!("unknown variant {other} (truncated-fit, no-refine)"),
    }
    // Sweeps of the graded fit's band without rebuilding (bench only).
    let env = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(v) = env("DEPTHMINE_BENCH_FINAL_BAND") {
        opts.fundamental.final_band = v;
    }
    if let Some(v) = env("DEPTHMINE_BENCH_FINAL_BAND_SIGMAS") {
        opts.fundamental.final_band_sigmas = v;
    }
    let mut results = Vec::with_capacity(scenes.len());
    for s in &scenes {
        let matches = matches_of(s);
        let size = ImageSize::new(s.width, s.height);
        let mut times = Vec::with_capacity(reps);
        let mut last = None;
        for _ in 0..reps.max(1) {
            let t = Instant::now();
            last = reconstruct_two_view(&matches, size, &opts).ok();
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        results.push(result_of(&s.id, times, last));
    }
    write_results(out, &results)
}

/// depthmine's focal search and triangulation on another estimator's F and inliers: the
/// paper's search alone, or with `refine` also the (f, R, t) refinement of depthmine's default.
pub fn run_focal(scenes: &Path, fundamentals: &Path, out: &Path, reps: usize, refine: bool) -> Result<()> {
    let scenes: Vec<SceneRecord> = read_jsonl(scenes)?;
    let fs: Vec<FundamentalRecord> = read_jsonl(fundamentals)?;
    let mut opts = TwoViewOptions::default();
    opts.refinement.enabled = refine;
    let mut results = Vec::with_capacity(scenes.len());
    for (s, f) in scenes.iter().zip(&fs) {
        anyhow::ensure!(s.id == f.id, "scene {} paired with fundamental {}", s.id, f.id);
        let matches = matches_of(s);
        let size = ImageSize::new(s.width, s.height);
        let Some(fm) = f.fundamental else {
            results.push(result_of(&s.id, vec![0.0], None));
            continue;
        };
        let fundamental = nalgebra::Matrix3::from_fn(|r, c| fm[r][c]);
        let mut times = Vec::with_capacity(reps);
        let mut last = None;
        for _ in 0..reps.max(1) {
            let t = Instant::now();
            last = reconstruct_from_fundamental(&matches, size, &fundamental, f.inliers.clone(), &opts).ok();
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        results.push(result_of(&s.id, times, last));
    }
    write_results(out, &results)
}
