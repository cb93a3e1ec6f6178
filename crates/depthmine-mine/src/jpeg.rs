//! JPEG encoding of the written frames: libjpeg-turbo (the `turbojpeg` feature, default) or
//! image-rs's pure-Rust encoder without it.
//!
//! libjpeg-turbo is ~5× faster here (640×360 at quality 92, 4:4:4: 1.7 vs 9.5 ms per frame; the
//! writing stage was 7–12 % of mining a textured clip), and its SIMD and plain-C paths write the
//! same bytes (its default integer DCT is exact; the determinism test runs with
//! `JSIMD_FORCENONE=1`). Both encoders write baseline 4:4:4 JPEGs at the same quality, but not
//! the same bytes, so a dataset's digest depends on the build.

/// Encodes an RGB8 frame of `width`×`height` as a baseline 4:4:4 JPEG at `quality` (1–100).
pub fn encode_rgb(rgb: &[u8], width: u32, height: u32, quality: u8) -> Result<Vec<u8>, String> {
    if rgb.len() != 3 * width as usize * height as usize {
        return Err(format!("{} bytes for a {width}×{height} RGB frame", rgb.len()));
    }
    encode_with_encoder(rgb, width, height, quality)
}

#[cfg(feature = "turbojpeg")]
fn encode_with_encoder(rgb: &[u8], width: u32, height: u32, quality: u8) -> Result<Vec<u8>, String> {
    let mut compressor = turbojpeg::Compressor::new().map_err(|e| e.to_string())?;
    compressor.set_quality(i32::from(quality));
    // 4:4:4 as image-rs writes: chroma at full resolution (relative-depth labels are per pixel).
    compressor.set_subsamp(turbojpeg::Subsamp::None);
    let image = turbojpeg::Image {
        pixels: rgb,
        width: width as usize,
        pitch: 3 * width as usize,
        height: height as usize,
        format: turbojpeg::PixelFormat::RGB,
    };
    compressor.compress_to_vec(image).map_err(|e| e.to_string())
}

#[cfg(not(feature = "turbojpeg"))]
fn encode_with_encoder(rgb: &[u8], width: u32, height: u32, quality: u8) -> Result<Vec<u8>, String> {
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, quality)
        .encode(rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| e.to_string())?;
    Ok(jpeg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth gradient with a sharp square: decoded back, it must be close to the original
    /// everywhere (a wrong stride, channel order or subsampling would not be).
    #[test]
    fn encoded_frames_decode_back_close_to_the_original() {
        let (w, h) = (97u32, 61u32);
        let mut rgb = Vec::with_capacity(3 * (w * h) as usize);
        for y in 0..h {
            for x in 0..w {
                let inside = (30..60).contains(&x) && (20..40).contains(&y);
                let v = if inside { 230 } else { (x * 2) as u8 };
                rgb.extend_from_slice(&[v, (y * 3) as u8, 255 - v]);
            }
        }
        let jpeg = encode_rgb(&rgb, w, h, 92).expect("encode");
        let decoded = image::load_from_memory_with_format(&jpeg, image::ImageFormat::Jpeg)
            .expect("decode")
            .to_rgb8();
        assert_eq!(decoded.dimensions(), (w, h));
        let err: Vec<i32> = decoded
            .as_raw()
            .iter()
            .zip(&rgb)
            .map(|(a, b)| (*a as i32 - *b as i32).abs())
            .collect();
        let mean = err.iter().sum::<i32>() as f64 / err.len() as f64;
        assert!(mean < 3.0, "mean abs error {mean}");
        // Red and blue swapped would be off by ~100 on the square's edges; 4:2:0 would smear
        // the square's chroma by more than a few levels.
        assert!(
            *err.iter().max().unwrap() < 60,
            "max abs error {}",
            err.iter().max().unwrap()
        );
        // Deterministic: the same bytes twice.
        assert_eq!(jpeg, encode_rgb(&rgb, w, h, 92).expect("encode"));
    }
}
