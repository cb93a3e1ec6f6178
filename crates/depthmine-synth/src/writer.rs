//! Writes a sequence in the TUM RGB-D layout, into a temporary folder renamed into place
//! when complete (a killed run never leaves a half-written sequence under the final name).

use std::io::Write;
use std::path::{Path, PathBuf};

use image::{ImageBuffer, Luma, Rgb};
use nalgebra::UnitQuaternion;

use crate::lens::Lens;
use crate::render::render_frame;
use crate::scenario::draw_scene;
use crate::texture::Photo;
use crate::tilt::Tilt;
use crate::{SynthError, SynthOptions, SynthSummary};

/// TUM's depth unit and the largest depth it can store.
const UNITS_PER_METRE: f32 = 5000.0;
const FRAME_RATE: f64 = 30.0;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SynthError + '_ {
    move |e| SynthError::Io {
        path: path.to_path_buf(),
        source: e,
    }
}

fn save<P: image::Pixel<Subpixel = S> + image::PixelWithColorType, S: image::Primitive>(
    img: &ImageBuffer<P, Vec<S>>,
    path: &Path,
) -> Result<(), SynthError>
where
    [S]: image::EncodableLayout,
{
    img.save(path).map_err(|e| SynthError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Generates the sequence of `options` into `out` (which must not exist or be empty).
pub fn write_sequence(
    out: &Path,
    options: &SynthOptions,
    photos: &[std::sync::Arc<Photo>],
) -> Result<SynthSummary, SynthError> {
    options.validate()?;
    if out.exists() && std::fs::read_dir(out).map_err(io(out))?.next().is_some() {
        return Err(SynthError::OutputExists(out.to_path_buf()));
    }
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "synth".into());
    let mut spec = draw_scene(options.seed, options.scenario, options.hfov_range_deg, photos);
    spec.lens = Lens::draw(options.seed, options.distortion_k1_max, options.readout_max_frames);
    spec.tilt = Tilt::draw(options.seed, options.tilt_max_deg);
    let focal_px = (f64::from(options.width) / 2.0) / (spec.hfov_deg.to_radians() / 2.0).tan();
    let corner_r2 =
        (f64::from(options.width).powi(2) + f64::from(options.height).powi(2)) / (4.0 * focal_px * focal_px);
    if !spec.lens.is_monotone_to(corner_r2) {
        return Err(SynthError::InvalidOptions(format!(
            "distortion k1 = {:.3} folds the image corners at HFOV {:.1}° (seed {}); lower the distortion bound or the field of view",
            spec.lens.k1, spec.hfov_deg, options.seed
        )));
    }
    let tmp: PathBuf = out.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    std::fs::remove_dir_all(&tmp).ok();
    for sub in ["rgb", "depth", "mask"] {
        std::fs::create_dir_all(tmp.join(sub)).map_err(io(&tmp))?;
    }
    let moving_objects = spec.objects.iter().filter(|o| o.is_moving()).count();
    let (mut rgb_txt, mut depth_txt, mut mask_txt, mut gt_txt) =
        (String::new(), String::new(), String::new(), String::new());
    for k in 0..options.frames {
        let frame = render_frame(&spec, k, options.width, options.height, options.seed);
        let stamp = format!("{:.6}", k as f64 / FRAME_RATE);
        let (w, h) = (options.width, options.height);
        let rgb = ImageBuffer::<Rgb<u8>, Vec<u8>>::from_raw(w, h, frame.rgb.iter().flatten().copied().collect())
            .ok_or_else(|| SynthError::InvalidOptions("frame buffer size".into()))?;
        let depth: Vec<u16> = frame
            .depth_m
            .iter()
            .map(|&z| {
                let v = (z * UNITS_PER_METRE).round();
                if z > 0.0 && v < f32::from(u16::MAX) {
                    v as u16
                } else {
                    0
                }
            })
            .collect();
        let depth = ImageBuffer::<Luma<u16>, Vec<u16>>::from_raw(w, h, depth)
            .ok_or_else(|| SynthError::InvalidOptions("depth buffer size".into()))?;
        save(&rgb, &tmp.join(format!("rgb/{k:04}.png")))?;
        save(&depth, &tmp.join(format!("depth/{k:04}.png")))?;
        rgb_txt.push_str(&format!("{stamp} rgb/{k:04}.png\n"));
        depth_txt.push_str(&format!("{stamp} depth/{k:04}.png\n"));
        if moving_objects > 0 {
            let mask: Vec<u8> = frame.moving.iter().map(|&m| if m { 255 } else { 0 }).collect();
            let mask = ImageBuffer::<Luma<u8>, Vec<u8>>::from_raw(w, h, mask)
                .ok_or_else(|| SynthError::InvalidOptions("mask buffer size".into()))?;
            save(&mask, &tmp.join(format!("mask/{k:04}.png")))?;
            mask_txt.push_str(&format!("{stamp} mask/{k:04}.png\n"));
        }
        let (rotation, centre) = spec.pose(k);
        let q = UnitQuaternion::from_rotation_matrix(&rotation);
        gt_txt.push_str(&format!(
            "{stamp} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9}\n",
            centre.x, centre.y, centre.z, q.i, q.j, q.k, q.w
        ));
    }
    let header = "# depthmine synth: timestamp filename\n";
    let write = |file: &str, body: &str| -> Result<(), SynthError> {
        let p = tmp.join(file);
        let mut f = std::fs::File::create(&p).map_err(io(&p))?;
        f.write_all(body.as_bytes()).map_err(io(&p))
    };
    write("rgb.txt", &format!("{header}{rgb_txt}"))?;
    write("depth.txt", &format!("{header}{depth_txt}"))?;
    write(
        "groundtruth.txt",
        &format!("# timestamp tx ty tz qx qy qz qw (camera-to-world)\n{gt_txt}"),
    )?;
    if moving_objects > 0 {
        write("mask.txt", &format!("{header}{mask_txt}"))?;
    } else {
        std::fs::remove_dir(tmp.join("mask")).map_err(io(&tmp))?;
    }
    let (cx, cy) = (
        (f64::from(options.width) - 1.0) / 2.0,
        (f64::from(options.height) - 1.0) / 2.0,
    );
    write("intrinsics.txt", &format!("{focal_px:.9} {focal_px:.9} {cx} {cy}\n"))?;
    let summary = SynthSummary {
        scenario: spec.scenario,
        hfov_deg: spec.hfov_deg,
        focal_px,
        frames: options.frames,
        moving_objects,
        lens: spec.lens,
        tilt: spec.tilt,
    };
    let meta = serde_json::json!({
        "generator": concat!("depthmine-synth ", env!("CARGO_PKG_VERSION")),
        "seed": options.seed,
        "scenario": spec.scenario,
        "hfov_deg": spec.hfov_deg,
        "focal_px": focal_px,
        "width": options.width,
        "height": options.height,
        "frames": options.frames,
        "moving_objects": moving_objects,
        "photometry": spec.photometry,
        "camera_path": spec.path,
        "lens": spec.lens,
        "tilt": spec.tilt,
    });
    write(
        "scenario.json",
        &format!("{}\n", serde_json::to_string_pretty(&meta).unwrap_or_default()),
    )?;
    if out.exists() {
        std::fs::remove_dir(out).map_err(io(out))?;
    }
    std::fs::rename(&tmp, out).map_err(io(out))?;
    Ok(summary)
}
