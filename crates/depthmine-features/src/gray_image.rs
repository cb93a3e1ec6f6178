//! Grey-scale images in f32, read from PNG, JPEG, PGM/PPM or TIFF (8 or 16 bit;
//! the format is guessed from the content, not the name) or handed over from
//! memory (the video decoder passes frames without a file).

use std::path::Path;

use crate::error::FeatureError;

/// Smallest side SIFT can work on (its border alone is 5 px, and an octave needs room).
pub const MIN_SIDE: u32 = 16;
/// Largest side accepted, to refuse absurd sizes before allocating.
pub const MAX_SIDE: u32 = 1 << 14;

/// A grey-scale image, row-major, values in [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct GrayImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Row-major intensities in [0, 1].
    pub pixels: Vec<f32>,
}

fn check_size(origin: &str, width: u32, height: u32) -> Result<(), FeatureError> {
    if width < MIN_SIDE || height < MIN_SIDE {
        return Err(FeatureError::TooSmall {
            origin: origin.into(),
            width,
            height,
            min: MIN_SIDE,
        });
    }
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(FeatureError::TooLarge {
            origin: origin.into(),
            width,
            height,
            max: MAX_SIDE,
        });
    }
    Ok(())
}

impl GrayImage {
    /// From 8-bit grey pixels (`origin` names the source in errors).
    pub fn from_luma8(width: u32, height: u32, pixels: &[u8], origin: &str) -> Result<Self, FeatureError> {
        check_size(origin, width, height)?;
        let expected = width as usize * height as usize;
        if pixels.len() != expected {
            return Err(FeatureError::BufferSize {
                origin: origin.into(),
                found: pixels.len(),
                expected,
            });
        }
        Ok(Self {
            width,
            height,
            pixels: pixels.iter().map(|&v| f32::from(v) / 255.0).collect(),
        })
    }

    /// From interleaved 8-bit RGB with row stride `stride` bytes (≥ 3·width), by the ITU-R BT.601
    /// luma weights OpenCV's `cvtColor(RGB2GRAY)` uses.
    pub fn from_rgb8_strided(
        width: u32,
        height: u32,
        data: &[u8],
        stride: usize,
        origin: &str,
    ) -> Result<Self, FeatureError> {
        check_size(origin, width, height)?;
        let (w, h) = (width as usize, height as usize);
        if stride < 3 * w || data.len() < stride * (h - 1) + 3 * w {
            return Err(FeatureError::BufferSize {
                origin: origin.into(),
                found: data.len(),
                expected: stride * h,
            });
        }
        let mut pixels = Vec::with_capacity(w * h);
        for y in 0..h {
            let row = &data[y * stride..y * stride + 3 * w];
            pixels.extend(
                row.chunks_exact(3)
                    .map(|p| (0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])) / 255.0),
            );
        }
        Ok(Self { width, height, pixels })
    }

    /// Reads an image file; colour is converted to grey, 16-bit keeps its precision.
    pub fn read(path: &Path) -> Result<Self, FeatureError> {
        let reader = image::ImageReader::open(path)
            .map_err(|e| FeatureError::Io {
                path: path.to_path_buf(),
                source: e,
            })?
            .with_guessed_format()
            .map_err(|e| FeatureError::Io {
                path: path.to_path_buf(),
                source: e,
            })?;
        let decoded = reader.decode().map_err(|e| FeatureError::Decode {
            path: path.to_path_buf(),
            source: e,
        })?;
        let origin = path.display().to_string();
        check_size(&origin, decoded.width(), decoded.height())?;
        let (width, height) = (decoded.width(), decoded.height());
        let pixels = match decoded {
            image::DynamicImage::ImageLuma8(g) => g.into_raw().into_iter().map(|v| f32::from(v) / 255.0).collect(),
            image::DynamicImage::ImageLuma16(g) => g.into_raw().into_iter().map(|v| f32::from(v) / 65535.0).collect(),
            other if other.color().has_color() => {
                let rgb = other.to_rgb8();
                return Self::from_rgb8_strided(width, height, rgb.as_raw(), 3 * width as usize, &origin);
            }
            other => other.to_luma32f().into_raw(),
        };
        Ok(Self { width, height, pixels })
    }

    /// 8-bit copy (rounded), as OpenCV's SIFT takes.
    pub fn to_u8(&self) -> Vec<u8> {
        self.pixels
            .iter()
            .map(|&v| crate::round::round_half_away(v.clamp(0.0, 1.0) * 255.0) as u8)
            .collect()
    }

    /// Standard deviation of the pixel values: near 0 means no texture to find features in.
    pub fn contrast(&self) -> f32 {
        let n = self.pixels.len().max(1) as f64;
        let mean = self.pixels.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var = self.pixels.iter().map(|&v| (f64::from(v) - mean).powi(2)).sum::<f64>() / n;
        var.sqrt() as f32
    }

    /// Half-size copy by 2×2 box averaging (odd last row/column dropped).
    pub fn half(&self) -> Self {
        let (w, h) = ((self.width / 2) as usize, (self.height / 2) as usize);
        let src_w = self.width as usize;
        let mut pixels = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let at = |dx: usize, dy: usize| self.pixels[(2 * y + dy) * src_w + 2 * x + dx];
                pixels.push(0.25 * (at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1)));
            }
        }
        Self {
            width: w as u32,
            height: h as u32,
            pixels,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_buffers_are_checked() {
        assert!(matches!(
            GrayImage::from_luma8(1, 1, &[0], "mem"),
            Err(FeatureError::TooSmall { .. })
        ));
        assert!(matches!(
            GrayImage::from_luma8(20, 20, &[0; 10], "mem"),
            Err(FeatureError::BufferSize { .. })
        ));
        let img = GrayImage::from_luma8(20, 20, &[255; 400], "mem").expect("ok");
        assert!(img.pixels.iter().all(|&v| v == 1.0));
        assert_eq!(img.contrast(), 0.0);
        assert_eq!(img.to_u8(), vec![255; 400]);
        let half = img.half();
        assert_eq!((half.width, half.height), (10, 10));
    }

    #[test]
    fn rgb_conversion_uses_luma_weights() {
        let mut rgb = vec![0u8; 16 * 16 * 3];
        for p in rgb.chunks_exact_mut(3) {
            p.copy_from_slice(&[255, 0, 0]);
        }
        let img = GrayImage::from_rgb8_strided(16, 16, &rgb, 48, "mem").expect("ok");
        assert!((img.pixels[0] - 0.299).abs() < 1e-6);
    }
}
