//! A two-view reconstruction as a COLMAP text model.
//!
//! COLMAP's pixel convention differs from depthmine's by half a pixel: COLMAP puts the image's
//! top-left *corner* at (0, 0), depthmine the centre of the top-left pixel (docs/architecture.md
//! §4). So every keypoint and the principal point move by +0.5 px; depthmine's assumed principal
//! point ((w − 1)/2, (h − 1)/2) becomes COLMAP's (w/2, h/2). The world frame is camera 1's:
//! image 1 has the identity pose, image 2 `cam2_from_cam1` (COLMAP stores `cam_from_world`).

use std::fmt::Write as _;
use std::path::Path;

use depthmine_geometry::{Match, Reconstruction};
use image::RgbImage;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

use crate::error::ExportError;

/// COLMAP's `SIMPLE_PINHOLE` camera: one focal length, a principal point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimplePinhole {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Focal length, pixels.
    pub focal_px: f64,
    /// Principal point, COLMAP pixel convention (corner at 0).
    pub cx_px: f64,
    /// See `cx_px`.
    pub cy_px: f64,
}

/// One registered image.
#[derive(Debug, Clone, PartialEq)]
pub struct ColmapImage {
    /// File name as COLMAP shows it.
    pub name: String,
    /// `cam_from_world` rotation as a unit quaternion.
    pub rotation: UnitQuaternion<f64>,
    /// `cam_from_world` translation.
    pub translation: Vector3<f64>,
    /// Keypoints in COLMAP's pixel convention, with the 0-based index of their 3D point.
    pub points2d: Vec<([f64; 2], usize)>,
}

/// One triangulated point, observed in both images.
#[derive(Debug, Clone, PartialEq)]
pub struct ColmapPoint {
    /// Position in the world (camera 1) frame, units of the baseline.
    pub xyz: Vector3<f64>,
    /// Colour sampled from image 1 (grey when no image was given).
    pub rgb: [u8; 3],
    /// Mean reprojection error over both views, pixels.
    pub error_px: f64,
    /// The index of its keypoint in image 1's and in image 2's `points2d`.
    pub point2d_index: [usize; 2],
}

/// A camera, two images and their points: what COLMAP's `cameras.txt`, `images.txt` and
/// `points3D.txt` hold.
#[derive(Debug, Clone, PartialEq)]
pub struct ColmapModel {
    /// The one camera both images share (the search estimates one focal length).
    pub camera: SimplePinhole,
    /// Image 1 (identity pose) and image 2.
    pub images: [ColmapImage; 2],
    /// The points in front of both cameras, in the order of the reconstruction's points.
    pub points: Vec<ColmapPoint>,
}

const GREY: [u8; 3] = [128, 128, 128];

/// Where the points' colours come from: one of the two images, at the reconstruction's size.
#[derive(Debug, Clone, Copy)]
pub struct Colours<'a> {
    /// The image.
    pub image: &'a RgbImage,
    /// Which view it is: 0 (image 1) or 1 (image 2).
    pub view: usize,
}

impl ColmapModel {
    /// The model of `reconstruction`, made from the `matches` it was reconstructed from.
    /// Points behind either camera are left out. Each point takes the colour of the pixel
    /// under its keypoint in `colours`' image (grey without one).
    pub fn from_two_view(
        reconstruction: &Reconstruction,
        matches: &[Match],
        image_names: [&str; 2],
        colours: Option<Colours>,
    ) -> Result<Self, ExportError> {
        let size = reconstruction.image_size;
        if let Some(Colours { image: img, view }) = colours {
            if view > 1 {
                return Err(ExportError::Mismatch(format!("colour view {view} is not 0 or 1")));
            }
            if img.dimensions() != (size.width, size.height) {
                return Err(ExportError::Mismatch(format!(
                    "colour image is {}×{}, the reconstruction {}×{}",
                    img.width(),
                    img.height(),
                    size.width,
                    size.height
                )));
            }
        }
        let mut points2d: [Vec<([f64; 2], usize)>; 2] = [Vec::new(), Vec::new()];
        let mut points = Vec::new();
        for p in reconstruction.points.iter().filter(|p| p.in_front) {
            let m = matches.get(p.match_index).ok_or_else(|| {
                ExportError::Mismatch(format!("point refers to match {} of {}", p.match_index, matches.len()))
            })?;
            let k = points.len();
            let (a, b) = (m.point_in_image1, m.point_in_image2);
            points2d[0].push(([a.x + 0.5, a.y + 0.5], k));
            points2d[1].push(([b.x + 0.5, b.y + 0.5], k));
            let rgb = colours.map_or(GREY, |c| {
                let at = if c.view == 0 { a } else { b };
                let x = (at.x.round().max(0.0) as u32).min(size.width - 1);
                let y = (at.y.round().max(0.0) as u32).min(size.height - 1);
                c.image.get_pixel(x, y).0
            });
            points.push(ColmapPoint {
                xyz: p.point_in_cam1,
                rgb,
                error_px: p.reproj_error_px,
                point2d_index: [k, k],
            });
        }
        let pose = &reconstruction.cam2_from_cam1;
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(pose.rotation));
        let [p1, p2] = points2d;
        Ok(Self {
            camera: SimplePinhole {
                width: size.width,
                height: size.height,
                focal_px: reconstruction.focal_px,
                cx_px: f64::from(size.width) / 2.0,
                cy_px: f64::from(size.height) / 2.0,
            },
            images: [
                ColmapImage {
                    name: image_names[0].to_owned(),
                    rotation: UnitQuaternion::identity(),
                    translation: Vector3::zeros(),
                    points2d: p1,
                },
                ColmapImage {
                    name: image_names[1].to_owned(),
                    rotation,
                    translation: pose.translation,
                    points2d: p2,
                },
            ],
            points,
        })
    }

    /// `cameras.txt`.
    pub fn cameras_txt(&self) -> String {
        let c = &self.camera;
        format!(
            "# Camera list with one line of data per camera:\n\
             #   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n\
             # Number of cameras: 1\n\
             1 SIMPLE_PINHOLE {} {} {} {} {}\n",
            c.width, c.height, c.focal_px, c.cx_px, c.cy_px
        )
    }

    /// `images.txt`.
    pub fn images_txt(&self) -> String {
        let mut s = String::from(
            "# Image list with two lines of data per image:\n\
             #   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n\
             #   POINTS2D[] as (X, Y, POINT3D_ID)\n",
        );
        let _ = writeln!(
            s,
            "# Number of images: 2, mean observations per image: {}",
            self.points.len()
        );
        for (i, image) in self.images.iter().enumerate() {
            // A quaternion and its negative are one rotation; COLMAP's files keep qw ≥ 0.
            let q = image.rotation.quaternion();
            let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
            let t = image.translation;
            let _ = writeln!(
                s,
                "{} {} {} {} {} {} {} {} 1 {}",
                i + 1,
                sign * q.w,
                sign * q.i,
                sign * q.j,
                sign * q.k,
                t.x,
                t.y,
                t.z,
                image.name
            );
            let row: Vec<String> = image
                .points2d
                .iter()
                .map(|([x, y], k)| format!("{x} {y} {}", k + 1))
                .collect();
            s.push_str(&row.join(" "));
            s.push('\n');
        }
        s
    }

    /// `points3D.txt`.
    pub fn points3d_txt(&self) -> String {
        let mut s = String::from(
            "# 3D point list with one line of data per point:\n\
             #   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n",
        );
        let _ = writeln!(s, "# Number of points: {}, mean track length: 2", self.points.len());
        for (k, p) in self.points.iter().enumerate() {
            let _ = writeln!(
                s,
                "{} {} {} {} {} {} {} {} 1 {} 2 {}",
                k + 1,
                p.xyz.x,
                p.xyz.y,
                p.xyz.z,
                p.rgb[0],
                p.rgb[1],
                p.rgb[2],
                p.error_px,
                p.point2d_index[0],
                p.point2d_index[1]
            );
        }
        s
    }

    /// Writes the three files into `dir` (created if missing), each atomically.
    pub fn write_text(&self, dir: &Path) -> Result<(), ExportError> {
        std::fs::create_dir_all(dir).map_err(ExportError::io(dir))?;
        depthmine_dataset::write_atomically(&dir.join("cameras.txt"), self.cameras_txt().as_bytes())?;
        depthmine_dataset::write_atomically(&dir.join("images.txt"), self.images_txt().as_bytes())?;
        depthmine_dataset::write_atomically(&dir.join("points3D.txt"), self.points3d_txt().as_bytes())?;
        Ok(())
    }

    /// The points with their colours, for [`crate::ply_bytes`].
    pub fn coloured_points(&self) -> Vec<([f64; 3], [u8; 3])> {
        self.points
            .iter()
            .map(|p| ([p.xyz.x, p.xyz.y, p.xyz.z], p.rgb))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use depthmine_geometry::synthetic::{SceneOptions, SyntheticScene};
    use depthmine_geometry::{reconstruct_two_view, TwoViewOptions};

    fn model() -> (Reconstruction, ColmapModel) {
        let scene = SyntheticScene::generate(SceneOptions {
            num_matches: 120,
            seed: 7,
            ..Default::default()
        });
        let r = reconstruct_two_view(&scene.matches, scene.options.size, &TwoViewOptions::default()).expect("ok");
        let m = ColmapModel::from_two_view(&r, &scene.matches, ["a.jpg", "b.jpg"], None).expect("model");
        (r, m)
    }

    /// The model's poses project every point onto its keypoints (COLMAP convention), which
    /// would fail with a wrong quaternion order, a transposed rotation or a missing half pixel.
    #[test]
    fn points_project_onto_their_keypoints() {
        let (r, m) = model();
        assert_eq!(m.points.len(), r.points.iter().filter(|p| p.in_front).count());
        let c = m.camera;
        for image in &m.images {
            for ([x, y], k) in &image.points2d {
                let p = image.rotation * m.points[*k].xyz + image.translation;
                let (u, v) = (c.focal_px * p.x / p.z + c.cx_px, c.focal_px * p.y / p.z + c.cy_px);
                let err = ((u - x).powi(2) + (v - y).powi(2)).sqrt();
                // Noisy synthetic matches: each point's own reprojection error bounds this.
                assert!(err <= 2.0 * m.points[*k].error_px + 1e-6, "error {err} px");
            }
        }
        let angle = m.images[1].rotation.angle_to(&UnitQuaternion::from_rotation_matrix(
            &Rotation3::from_matrix_unchecked(r.cam2_from_cam1.rotation),
        ));
        assert!(angle < 1e-12);
    }

    #[test]
    fn text_files_have_one_line_per_item() {
        let (_, m) = model();
        let images = m.images_txt();
        let data: Vec<&str> = images.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(data.len(), 4);
        assert!(data[0].starts_with("1 1 0 0 0 0 0 0 1 a.jpg"), "{}", data[0]);
        assert_eq!(data[1].split(' ').count(), 3 * m.points.len());
        let pts = m.points3d_txt();
        assert_eq!(pts.lines().filter(|l| !l.starts_with('#')).count(), m.points.len());
        assert!(m
            .cameras_txt()
            .contains(&format!("1 SIMPLE_PINHOLE {} {}", m.camera.width, m.camera.height)));
    }

    #[test]
    fn wrong_colour_size_and_foreign_matches_are_refused() {
        let (r, _) = model();
        let img = RgbImage::new(3, 3);
        let scene = SyntheticScene::generate(SceneOptions {
            num_matches: 120,
            seed: 7,
            ..Default::default()
        });
        let colours = Colours { image: &img, view: 0 };
        assert!(ColmapModel::from_two_view(&r, &scene.matches, ["a", "b"], Some(colours)).is_err());
        assert!(ColmapModel::from_two_view(&r, &scene.matches[..3], ["a", "b"], None).is_err());
    }
}
