//! Augmentation as in Chen et al.'s training code: random zoom (crop of a smaller window),
//! rotation by up to ±10° and horizontal flip, applied to the image and its points through
//! one affine map (one bilinear resample straight to the training size).

use image::RgbImage;
use rand::Rng;

use crate::data::PointPair;
use crate::model::InputSize;

/// Options of [`augment_sample`]. `AugmentOptions::none()` only resizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AugmentOptions {
    /// Zoom factor drawn from [1, max_zoom] (a crop of 1/zoom of each side). Default 1.25.
    pub max_zoom: f64,
    /// Rotation drawn from ±max_rotation_deg. Default 10.
    pub max_rotation_deg: f64,
    /// Flip horizontally with probability ½. Default true.
    pub flip: bool,
}

impl Default for AugmentOptions {
    fn default() -> Self {
        Self {
            max_zoom: 1.25,
            max_rotation_deg: 10.0,
            flip: true,
        }
    }
}

impl AugmentOptions {
    /// No augmentation: a plain resize.
    pub fn none() -> Self {
        Self {
            max_zoom: 1.0,
            max_rotation_deg: 0.0,
            flip: false,
        }
    }
}

/// An image at training size (planar RGB in [0, 1], `3 × height × width`) and its pairs in the
/// output's normalised coordinates (pairs that left the image are dropped).
#[derive(Debug, Clone)]
pub struct PreparedSample {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Channel-major RGB in [0, 1], `3 × height × width`.
    pub rgb: Vec<f32>,
    /// The pairs in the prepared image's coordinates ([0, 1]).
    pub pairs: Vec<PointPair>,
}

type Affine = [[f64; 3]; 3];

fn mul(a: &Affine, b: &Affine) -> Affine {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

fn apply(m: &Affine, x: f64, y: f64) -> (f64, f64) {
    (m[0][0] * x + m[0][1] * y + m[0][2], m[1][0] * x + m[1][1] * y + m[1][2])
}

fn invert(m: &Affine) -> Affine {
    // Affine 2×3 part: [A t; 0 1]⁻¹ = [A⁻¹ −A⁻¹t; 0 1].
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let (a, b, c, d) = (m[1][1] / det, -m[0][1] / det, -m[1][0] / det, m[0][0] / det);
    [
        [a, b, -(a * m[0][2] + b * m[1][2])],
        [c, d, -(c * m[0][2] + d * m[1][2])],
        [0.0, 0.0, 1.0],
    ]
}

/// The map from output pixel-centre coordinates to input pixel-centre coordinates.
fn output_to_input(
    (w_in, h_in): (f64, f64),
    (w_out, h_out): (f64, f64),
    zoom: f64,
    offset: (f64, f64),
    angle_rad: f64,
    flip: bool,
) -> Affine {
    let t = |x: f64, y: f64| -> Affine { [[1.0, 0.0, x], [0.0, 1.0, y], [0.0, 0.0, 1.0]] };
    let s = |x: f64, y: f64| -> Affine { [[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, 1.0]] };
    let (sin, cos) = angle_rad.sin_cos();
    let rot: Affine = [[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]];
    // Output pixel → normalised [0, 1] (with the flip) → the crop window → input pixels
    // (+0.5 convention) → rotation about the window's centre.
    let to_norm = mul(&s(1.0 / w_out, 1.0 / h_out), &t(0.5, 0.5));
    let flip_m: Affine = if flip {
        [[-1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    } else {
        t(0.0, 0.0)
    };
    let crop = mul(&t(offset.0, offset.1), &s(1.0 / zoom, 1.0 / zoom));
    let to_px = s(w_in, h_in);
    let centre = ((offset.0 + 0.5 / zoom) * w_in, (offset.1 + 0.5 / zoom) * h_in);
    let rotate = mul(&mul(&t(centre.0, centre.1), &rot), &t(-centre.0, -centre.1));
    let m = mul(&rotate, &mul(&to_px, &mul(&crop, &mul(&flip_m, &to_norm))));
    mul(&t(-0.5, -0.5), &m)
}

fn bilinear(img: &RgbImage, x: f64, y: f64, out: &mut [f32; 3]) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let (x, y) = (x.clamp(0.0, (w - 1) as f64), y.clamp(0.0, (h - 1) as f64));
    let (x0, y0) = (x.floor() as i64, y.floor() as i64);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
    let p = |xx: i64, yy: i64| img.get_pixel(xx as u32, yy as u32).0;
    let (a, b, c, d) = (p(x0, y0), p(x1, y0), p(x0, y1), p(x1, y1));
    for k in 0..3 {
        let top = f32::from(a[k]) * (1.0 - fx) + f32::from(b[k]) * fx;
        let bottom = f32::from(c[k]) * (1.0 - fx) + f32::from(d[k]) * fx;
        out[k] = (top * (1.0 - fy) + bottom * fy) / 255.0;
    }
}

/// Augments and resizes one sample to `width × height`.
pub fn augment_sample(
    image: &RgbImage,
    pairs: &[PointPair],
    size: InputSize,
    options: &AugmentOptions,
    rng: &mut impl Rng,
) -> PreparedSample {
    let InputSize { width, height } = size;
    let zoom = if options.max_zoom > 1.0 {
        rng.random_range(1.0..options.max_zoom)
    } else {
        1.0
    };
    let free = 1.0 - 1.0 / zoom;
    let offset = if free > 0.0 {
        (rng.random_range(0.0..free), rng.random_range(0.0..free))
    } else {
        (0.0, 0.0)
    };
    let angle = if options.max_rotation_deg > 0.0 {
        rng.random_range(-options.max_rotation_deg..options.max_rotation_deg)
            .to_radians()
    } else {
        0.0
    };
    let flip = options.flip && rng.random_bool(0.5);
    let (w_in, h_in) = (f64::from(image.width()), f64::from(image.height()));
    let m = output_to_input((w_in, h_in), (width as f64, height as f64), zoom, offset, angle, flip);
    let mut rgb = vec![0f32; 3 * width * height];
    let mut px = [0f32; 3];
    for y in 0..height {
        for x in 0..width {
            let (xi, yi) = apply(&m, x as f64, y as f64);
            bilinear(image, xi, yi, &mut px);
            for k in 0..3 {
                rgb[k * width * height + y * width + x] = px[k];
            }
        }
    }
    let inv = invert(&m);
    let to_out = |yn: f32, xn: f32| -> Option<(f32, f32)> {
        let (xi, yi) = (f64::from(xn) * w_in - 0.5, f64::from(yn) * h_in - 0.5);
        let (xo, yo) = apply(&inv, xi, yi);
        let (u, v) = ((xo + 0.5) / width as f64, (yo + 0.5) / height as f64);
        ((0.0..1.0).contains(&u) && (0.0..1.0).contains(&v)).then_some((v as f32, u as f32))
    };
    let pairs = pairs
        .iter()
        .filter_map(|p| {
            let (y_a, x_a) = to_out(p.y_a, p.x_a)?;
            let (y_b, x_b) = to_out(p.y_b, p.x_b)?;
            Some(PointPair {
                y_a,
                x_a,
                y_b,
                x_b,
                relation: p.relation,
            })
        })
        .collect();
    PreparedSample {
        width,
        height,
        rgb,
        pairs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// An image whose pixels encode their own coordinates, so a point's colour after warping
    /// tells where it came from.
    fn coordinate_image(w: u32, h: u32) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([(x * 255 / (w - 1)) as u8, (y * 255 / (h - 1)) as u8, 128])
        })
    }

    #[test]
    fn points_move_with_the_image() {
        let img = coordinate_image(200, 120);
        let pairs: Vec<PointPair> = (0..50)
            .map(|i| {
                let f = i as f32 / 50.0;
                PointPair {
                    y_a: 0.2 + 0.6 * f,
                    x_a: 0.3 + 0.4 * f,
                    y_b: 0.5,
                    x_b: 0.8 - 0.5 * f,
                    relation: 1,
                }
            })
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for trial in 0..20 {
            let s = augment_sample(
                &img,
                &pairs,
                InputSize { width: 64, height: 48 },
                &AugmentOptions::default(),
                &mut rng,
            );
            assert!(!s.pairs.is_empty(), "trial {trial}");
            for p in &s.pairs {
                // The warped image at the warped point has the colour of the original point.
                let (x, y) = (crate::loss::pixel(p.x_a, 64), crate::loss::pixel(p.y_a, 48));
                let red = s.rgb[y * 64 + x];
                let green = s.rgb[64 * 48 + y * 64 + x];
                let original = pairs
                    .iter()
                    .map(|q| (q.x_a - red).abs() + (q.y_a - green).abs())
                    .fold(f32::INFINITY, f32::min);
                assert!(
                    original < 0.06,
                    "trial {trial}: colour ({red}, {green}) matches no source point ({original})"
                );
            }
        }
    }

    #[test]
    fn no_augmentation_is_a_plain_resize() {
        let img = coordinate_image(100, 60);
        let p = PointPair {
            y_a: 0.25,
            x_a: 0.75,
            y_b: 0.5,
            x_b: 0.1,
            relation: -1,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let s = augment_sample(
            &img,
            &[p],
            InputSize { width: 50, height: 30 },
            &AugmentOptions::none(),
            &mut rng,
        );
        let q = s.pairs[0];
        assert!(
            (q.y_a - 0.25).abs() < 1e-5 && (q.x_a - 0.75).abs() < 1e-5 && (q.x_b - 0.1).abs() < 1e-5,
            "{q:?}"
        );
        assert_eq!(q.relation, -1);
    }

    #[test]
    fn a_flip_mirrors_x() {
        let img = coordinate_image(100, 60);
        let p = PointPair {
            y_a: 0.5,
            x_a: 0.2,
            y_b: 0.5,
            x_b: 0.9,
            relation: 1,
        };
        let flip_only = AugmentOptions {
            max_zoom: 1.0,
            max_rotation_deg: 0.0,
            flip: true,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut flipped = false;
        for _ in 0..10 {
            let q = augment_sample(&img, &[p], InputSize { width: 100, height: 60 }, &flip_only, &mut rng).pairs[0];
            if (q.x_a - 0.8).abs() < 1e-4 {
                flipped = true;
                assert!((q.x_b - 0.1).abs() < 1e-4);
            } else {
                assert!((q.x_a - 0.2).abs() < 1e-4);
            }
        }
        assert!(flipped);
    }
}
