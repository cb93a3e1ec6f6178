//! Writing one chosen frame: its relative-depth pairs sampled from the chosen reconstruction,
//! the JPEG and the `.npy` annotation (each atomically), and its line of `records.jsonl`.

use depthmine_dataset::manifest::ImageRecord;
use depthmine_dataset::{seed, sha256_hex, write_atomically, write_npy_f32, Layout};
use depthmine_export::{ColmapModel, Colours};

use crate::error::MineError;
use crate::frame_choice::Candidate;
use crate::frame_window::HeldFrame;
use crate::options::MineOptions;
use crate::pair_job::PairGeometry;
use crate::relative_depth::sample_relative_pairs;

/// Which video a frame belongs to, and what every image of it records.
pub struct VideoOutput<'a> {
    /// The dataset folder.
    pub layout: &'a Layout,
    /// The video's id (its folder in `images/` and `annotations/`).
    pub video_id: &'a str,
    /// The input as given.
    pub input: &'a str,
    /// The video's seed.
    pub video_seed: u64,
    /// SHA-256 of the QANet model.
    pub model_sha256: &'a str,
}

/// The annotation of `pairs` as a float32 5×N array: rows y_A, x_A, y_B, x_B, r.
fn annotation(pairs: &[crate::relative_depth::RelativePair], width: u32, height: u32) -> Vec<u8> {
    let n = pairs.len();
    let mut data = vec![0f32; 5 * n];
    for (k, p) in pairs.iter().enumerate() {
        for (row, v) in p.normalized(width, height).into_iter().enumerate() {
            data[row * n + k] = v;
        }
    }
    write_npy_f32(&[5, n], &data)
}

/// The COLMAP model of the frame's reconstruction beside its image, coloured from the frame.
fn write_colmap_model(
    out: &VideoOutput,
    held: &HeldFrame,
    chosen: &Candidate,
    geometry: &PairGeometry,
) -> Result<(), MineError> {
    let frame = &held.frame;
    let dir = out.layout.path(&Layout::reconstruction_rel(out.video_id, frame.index));
    let format_error = |message: String| MineError::Format {
        path: dir.clone(),
        message,
    };
    let rgb = image::RgbImage::from_raw(frame.size.width, frame.size.height, frame.rgb.clone())
        .ok_or_else(|| format_error("frame buffer does not match its size".into()))?;
    let (a, b) = if chosen.view == 0 {
        (frame.index, chosen.paired_frame)
    } else {
        (chosen.paired_frame, frame.index)
    };
    let names = [format!("{a:06}.jpg"), format!("{b:06}.jpg")];
    let colours = Colours {
        image: &rgb,
        view: chosen.view,
    };
    let model = ColmapModel::from_two_view(
        &geometry.reconstruction,
        &geometry.matches,
        [&names[0], &names[1]],
        Some(colours),
    )
    .map_err(|e| format_error(e.to_string()))?;
    model.write_text(&dir).map_err(|e| format_error(e.to_string()))
}

/// The frame's annotation from `candidate`, or `None` when it gives too few relative-depth pairs.
fn annotation_of(
    out: &VideoOutput,
    held: &HeldFrame,
    candidate: &Candidate,
    options: &MineOptions,
) -> Option<(Vec<u8>, usize)> {
    let frame = &held.frame;
    let seed = seed::frame_seed(out.video_seed, frame.index);
    let pairs = sample_relative_pairs(&candidate.record, candidate.view, &options.relative, seed);
    if pairs.len() < options.relative.min_pairs_per_image.max(1) {
        return None;
    }
    Some((annotation(&pairs, frame.size.width, frame.size.height), pairs.len()))
}

/// Writes the annotation the frame would have from `candidate`, one of its other kept
/// reconstructions, to its alternative path (`Layout::annotation_alternative_rel`), and returns
/// the image record it would have then (`None` with too few pairs). The image is the frame's.
pub fn write_alternative(
    out: &VideoOutput,
    held: &HeldFrame,
    candidate: &Candidate,
    options: &MineOptions,
) -> Result<Option<ImageRecord>, MineError> {
    let Some((npy, num_pairs)) = annotation_of(out, held, candidate, options) else {
        return Ok(None);
    };
    let index = held.frame.index;
    let annotation_path = Layout::annotation_alternative_rel(out.video_id, index, candidate.paired_frame);
    write_atomically(&out.layout.path(&annotation_path), &npy)?;
    let image_path = Layout::image_rel(out.video_id, index);
    Ok(Some(image_record(
        out,
        held,
        candidate,
        image_path,
        annotation_path,
        num_pairs,
        &npy,
    )))
}

/// The line of `records.jsonl` of the frame written from `candidate`.
fn image_record(
    out: &VideoOutput,
    held: &HeldFrame,
    candidate: &Candidate,
    image_path: String,
    annotation_path: String,
    num_pairs: usize,
    npy: &[u8],
) -> ImageRecord {
    let frame = &held.frame;
    let record = &candidate.record;
    ImageRecord {
        image_path,
        annotation_path,
        video: out.input.to_string(),
        video_id: out.video_id.to_string(),
        frame: frame.index,
        paired_frame: candidate.paired_frame,
        score: candidate.score,
        focal_px: record.focal_px,
        focal_observable: record.focal_observable,
        num_matches: record.num_matches,
        num_inliers: record.points.len(),
        num_pairs,
        width: frame.size.width,
        height: frame.size.height,
        timings_ms: candidate.timings,
        annotation_sha256: sha256_hex(npy),
        depthmine_version: env!("CARGO_PKG_VERSION").to_string(),
        model_sha256: out.model_sha256.to_string(),
    }
}

/// Writes the frame's image and annotation, or nothing (`None`) when its reconstruction gives
/// too few relative-depth pairs.
pub fn write_image(
    out: &VideoOutput,
    held: &HeldFrame,
    chosen: &Candidate,
    options: &MineOptions,
) -> Result<Option<ImageRecord>, MineError> {
    let frame = &held.frame;
    let Some((npy, num_pairs)) = annotation_of(out, held, chosen, options) else {
        return Ok(None);
    };
    let (w, h) = (frame.size.width, frame.size.height);
    let image_path = Layout::image_rel(out.video_id, frame.index);
    let annotation_path = Layout::annotation_rel(out.video_id, frame.index);
    let jpeg = crate::jpeg::encode_rgb(&frame.rgb, w, h, options.jpeg_quality).map_err(|e| MineError::Format {
        path: out.layout.path(&image_path),
        message: format!("JPEG encoding failed: {e}"),
    })?;
    write_atomically(&out.layout.path(&image_path), &jpeg)?;
    write_atomically(&out.layout.path(&annotation_path), &npy)?;
    if let Some(geometry) = &chosen.geometry {
        write_colmap_model(out, held, chosen, geometry)?;
    }
    Ok(Some(image_record(
        out,
        held,
        chosen,
        image_path,
        annotation_path,
        num_pairs,
        &npy,
    )))
}
