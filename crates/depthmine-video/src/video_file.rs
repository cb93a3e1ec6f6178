//! A video file decoded in process by FFmpeg (ffmpeg-next), one frame at a time, converted
//! to RGB8 at the working size by swscale (half-size previews of 4:2:0 frames by
//! [`crate::preview`]).

use std::path::{Path, PathBuf};
use std::sync::Once;

use ffmpeg::format::Pixel;
use ffmpeg::software::scaling::{Context as Scaler, Flags};
use ffmpeg::util::frame::video::Video;
use ffmpeg_next as ffmpeg;

use crate::error::VideoError;
use crate::frame::{Frame, FrameSize};
use crate::preview::{half_size_rgb, Yuv420};
use crate::source::{check_size, FrameSource, ScannedFrame, VideoOptions};

/// The demuxers opened by default: video containers and raw video streams, none of which
/// reads a second file (no hls, concat, image2 patterns, subtitles or network formats).
pub const ALLOWED_DEMUXERS: &str = "mov,mp4,m4a,3gp,3g2,mj2,matroska,webm,avi,flv,mpegts,mpeg,mpegvideo,\
h264,hevc,m4v,mjpeg,asf,ogg,nut,mxf,dv,gif,yuv4mpegpipe,ivf,obu";

/// A video file decoded in process by FFmpeg, frames scaled to the working size.
pub struct VideoFile {
    path: PathBuf,
    input: ffmpeg::format::context::Input,
    stream_index: usize,
    time_base: f64,
    decoder: ffmpeg::decoder::Video,
    scaler: Option<CachedScaler>,
    /// The scaler of `next_preview` (half the working size).
    preview_scaler: Option<CachedScaler>,
    size: FrameSize,
    options: VideoOptions,
    next_index: usize,
    flushed: bool,
    finished: bool,
}

/// A scaler with the (format, width, height) of the decoded frames it was built for.
type CachedScaler = (Scaler, Pixel, u32, u32);

/// A decoding error at frame `frame` of `path` (a free function: `convert` holds a mutable
/// borrow of one scaler field while it needs the error).
fn decode_error(path: &Path, frame: usize, e: ffmpeg::Error) -> VideoError {
    VideoError::Decode {
        path: path.to_path_buf(),
        frame,
        message: e.to_string(),
    }
}

fn init() {
    static INIT: Once = Once::new();
    INIT.call_once(|| {
        // Errors of initialisation resurface when opening the file.
        ffmpeg::init().ok();
        // FFmpeg's own log goes to stderr; a library must not print.
        ffmpeg::util::log::set_level(ffmpeg::util::log::Level::Quiet);
    });
}

impl VideoFile {
    /// Opens a video file; an error when FFmpeg cannot open it or it has no video stream.
    pub fn open(path: &Path, options: &VideoOptions) -> Result<Self, VideoError> {
        init();
        let p = PathBuf::from(path);
        let open_err = |e: ffmpeg::Error| VideoError::Open {
            path: p.clone(),
            message: e.to_string(),
        };
        let input = if options.allow_any_demuxer {
            ffmpeg::format::input(&path).map_err(open_err)?
        } else {
            let mut dict = ffmpeg::Dictionary::new();
            dict.set("protocol_whitelist", "file");
            dict.set("format_whitelist", ALLOWED_DEMUXERS);
            ffmpeg::format::input_with_dictionary(&path, dict).map_err(|e| VideoError::Open {
                path: p.clone(),
                message: format!(
                    "{e} (only local video containers are opened by default: {ALLOWED_DEMUXERS}; \
                     playlists that open other files are refused)"
                ),
            })?
        };
        let stream = input
            .streams()
            .best(ffmpeg::media::Type::Video)
            .ok_or_else(|| VideoError::NoVideoStream { path: p.clone() })?;
        let stream_index = stream.index();
        let tb = stream.time_base();
        let time_base = if tb.denominator() != 0 {
            f64::from(tb.numerator()) / f64::from(tb.denominator())
        } else {
            0.0
        };
        let context = ffmpeg::codec::context::Context::from_parameters(stream.parameters()).map_err(open_err)?;
        let decoder = context.decoder().video().map_err(open_err)?;
        check_size(path, decoder.width(), decoder.height(), options)?;
        let native = FrameSize {
            width: decoder.width(),
            height: decoder.height(),
        };
        Ok(Self {
            path: p,
            input,
            stream_index,
            time_base,
            decoder,
            scaler: None,
            preview_scaler: None,
            size: native.fit_long_side(options.max_long_side),
            options: *options,
            next_index: 0,
            flushed: false,
            finished: false,
        })
    }

    fn decode_error(&self, e: ffmpeg::Error) -> VideoError {
        decode_error(&self.path, self.next_index, e)
    }

    /// The next decoded frame in the stream's own format, `None` at the end.
    fn decode_next(&mut self) -> Result<Option<Video>, VideoError> {
        if self.finished || self.options.max_frames.is_some_and(|m| self.next_index >= m) {
            return Ok(None);
        }
        let mut decoded = Video::empty();
        loop {
            if self.decoder.receive_frame(&mut decoded).is_ok() {
                return Ok(Some(decoded));
            }
            if self.flushed {
                self.finished = true;
                return Ok(None);
            }
            let mut packet = ffmpeg::Packet::empty();
            match packet.read(&mut self.input) {
                Ok(()) => {
                    if packet.stream() == self.stream_index {
                        // A damaged packet is skipped, as players do; a file with no
                        // decodable frame at all still fails (0 frames) further up.
                        self.decoder.send_packet(&packet).ok();
                    }
                }
                Err(ffmpeg::Error::Eof) => {
                    self.decoder.send_eof().ok();
                    self.flushed = true;
                }
                Err(e) => {
                    // A truncated file ends the stream: flush what was decoded.
                    if self.next_index == 0 {
                        return Err(self.decode_error(e));
                    }
                    self.decoder.send_eof().ok();
                    self.flushed = true;
                }
            }
        }
    }

    /// The next frame at the working size, or at the preview size; `None` at the end.
    fn next_converted(&mut self, preview: bool) -> Result<Option<Frame>, VideoError> {
        let Some(decoded) = self.decode_next()? else {
            return Ok(None);
        };
        let frame = self.convert(&decoded, preview)?;
        self.next_index += 1;
        Ok(Some(frame))
    }

    /// Converts the decoded frame `next_index` to RGB8 at the working size, or at the preview
    /// size (rebuilding the scaler when the stream changes format or size mid-way).
    fn convert(&mut self, decoded: &Video, preview: bool) -> Result<Frame, VideoError> {
        if preview {
            if let Some(planes) = half_size_planes(decoded, self.size) {
                return Ok(Frame {
                    index: self.next_index,
                    size: preview_size(self.size),
                    rgb: half_size_rgb(&planes),
                    time_s: self.time_s(decoded),
                });
            }
        }
        self.scale(decoded, preview)
    }

    /// The presentation time of `decoded`, seconds.
    fn time_s(&self, decoded: &Video) -> Option<f64> {
        decoded.timestamp().map(|t| t as f64 * self.time_base)
    }

    /// [`Self::convert`] by swscale.
    fn scale(&mut self, decoded: &Video, preview: bool) -> Result<Frame, VideoError> {
        let size = if preview { preview_size(self.size) } else { self.size };
        let key = (decoded.format(), decoded.width(), decoded.height());
        let cached = if preview {
            &mut self.preview_scaler
        } else {
            &mut self.scaler
        };
        if cached.as_ref().is_none_or(|(_, f, w, h)| (*f, *w, *h) != key) {
            let scaler = Scaler::get(
                key.0,
                key.1,
                key.2,
                Pixel::RGB24,
                size.width,
                size.height,
                // BITEXACT | ACCURATE_RND: swscale's SIMD colour conversion otherwise rounds
                // differently from its C path (bikes.mp4 to RGB: other bytes with
                // `ffmpeg -cpuflags 0`), so frames, and all that follows, would depend on the CPU.
                Flags::AREA | Flags::BITEXACT | Flags::ACCURATE_RND,
            )
            .map_err(|e| decode_error(&self.path, self.next_index, e))?;
            *cached = Some((scaler, key.0, key.1, key.2));
        }
        let mut rgb = Video::empty();
        if let Some((scaler, ..)) = cached.as_mut() {
            scaler
                .run(decoded, &mut rgb)
                .map_err(|e| decode_error(&self.path, self.next_index, e))?;
        }
        // Rows are padded to the stride: copy width·3 bytes of each.
        let (w, h) = (size.width as usize, size.height as usize);
        let stride = rgb.stride(0);
        let data = rgb.data(0);
        let mut packed = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            packed.extend_from_slice(&data[y * stride..y * stride + w * 3]);
        }
        let time_s = self.time_s(decoded);
        Ok(Frame {
            index: self.next_index,
            size,
            rgb: packed,
            time_s,
        })
    }
}

/// The 4:2:0 planes of `decoded` when its preview can be taken from them directly: the
/// frame is at the working size, which is even, and the preview is half of it each way.
fn half_size_planes(decoded: &Video, size: FrameSize) -> Option<Yuv420<'_>> {
    let full_range = match decoded.format() {
        Pixel::YUV420P => false,
        // swscale takes the range from the format alone, so the same here.
        Pixel::YUVJ420P => true,
        _ => return None,
    };
    let (w, h) = (decoded.width(), decoded.height());
    let half = preview_size(size);
    if (w, h) != (size.width, size.height) || (half.width * 2, half.height * 2) != (w, h) {
        return None;
    }
    let planes = Yuv420 {
        y: decoded.data(0),
        y_stride: decoded.stride(0),
        u: decoded.data(1),
        u_stride: decoded.stride(1),
        v: decoded.data(2),
        v_stride: decoded.stride(2),
        width: w as usize,
        height: h as usize,
        full_range,
    };
    planes.is_consistent().then_some(planes)
}

/// The size of [`FrameSource::next_preview`]'s frames: half the working size each way,
/// rounded up, at least 16×16 (the shot detector's thumbnail) unless the frames are smaller.
fn preview_size(size: FrameSize) -> FrameSize {
    let half = |v: u32| v.div_ceil(2).max(v.min(16));
    FrameSize {
        width: half(size.width),
        height: half(size.height),
    }
}

impl FrameSource for VideoFile {
    fn path(&self) -> &Path {
        &self.path
    }

    fn size(&self) -> FrameSize {
        self.size
    }

    fn next_frame(&mut self) -> Result<Option<Frame>, VideoError> {
        self.next_converted(false)
    }

    fn next_preview(&mut self) -> Result<Option<Frame>, VideoError> {
        // Half the size each way: a quarter of the colour conversion (shot detection converts
        // every frame of the video only for its statistics).
        self.next_converted(true)
    }

    fn next_scanned(&mut self, wants_full: &mut dyn FnMut(&Frame) -> bool) -> Result<Option<ScannedFrame>, VideoError> {
        let Some(decoded) = self.decode_next()? else {
            return Ok(None);
        };
        let preview = self.convert(&decoded, true)?;
        let full = if wants_full(&preview) {
            Some(self.convert(&decoded, false)?)
        } else {
            None
        };
        self.next_index += 1;
        Ok(Some(ScannedFrame { preview, full }))
    }

    fn skip_frame(&mut self) -> Result<bool, VideoError> {
        // Decoding cannot be skipped (later frames predict from this one), the colour
        // conversion can: it is ~45 % of a frame's time (BITEXACT swscale at 640×272).
        let more = self.decode_next()?.is_some();
        self.next_index += usize::from(more);
        Ok(more)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direct half-size previews of 4:2:0 frames against swscale's area-scaled ones, on
    /// the real clips here (skipped when absent).
    #[test]
    fn direct_previews_are_swscales_to_a_few_levels() {
        let Some(dir) = depthmine_groundtruth::locate_shared_data(Path::new(env!("CARGO_MANIFEST_DIR"))) else {
            eprintln!("skipped: shared/data not found (set DEPTHMINE_SHARED_DATA)");
            return;
        };
        let native = VideoOptions {
            max_long_side: None,
            ..VideoOptions::default()
        };
        for (name, options) in [
            ("bikes.mp4", VideoOptions::default()),
            ("carphone_pristine.mp4", VideoOptions::default()),
            ("apple.mp4", native),
        ] {
            let mut src = VideoFile::open(&dir.join("video").join(name), &options).expect("opens");
            let (mut histogram, mut count) = ([0u64; 256], 0u64);
            let mut signed = 0i64;
            for _ in 0..12 {
                let decoded = src.decode_next().expect("decodes").expect("a frame");
                let planes = half_size_planes(&decoded, src.size).expect("4:2:0 at the working size");
                let direct = half_size_rgb(&planes);
                let scaled = src.scale(&decoded, true).expect("scales");
                assert_eq!(direct.len(), scaled.rgb.len(), "{name}");
                for (a, b) in direct.iter().zip(&scaled.rgb) {
                    signed += i64::from(*a) - i64::from(*b);
                    histogram[usize::from(a.abs_diff(*b))] += 1;
                }
                count += direct.len() as u64;
                src.next_index += 1;
            }
            let mean = histogram
                .iter()
                .enumerate()
                .map(|(d, &n)| d as f64 * n as f64)
                .sum::<f64>()
                / count as f64;
            let within_4 = histogram[..=4].iter().sum::<u64>() as f64 / count as f64;
            // swscale's exact path gives 1–2 levels below the BT.601 matrix (measured on flat
            // frames: a grey of luma 126 comes out 126 instead of 128), so the direct preview is
            // brighter by about that, never darker on average.
            let bias = signed as f64 / count as f64;
            assert!(
                mean < 2.0 && (0.0..2.0).contains(&bias),
                "{name}: mean difference {mean}, bias {bias}"
            );
            // (bikes and apple: 99.9 % within 4 levels; the small, sharp carphone frames 96.3 %,
            // where swscale's chroma, sited half a pixel off, is interpolated across edges.)
            assert!(within_4 > 0.95, "{name}: {within_4} of the values within 4 levels");
        }
        // A frame that is not at the working size takes swscale's path.
        let mut src = VideoFile::open(&dir.join("video").join("apple.mp4"), &VideoOptions::default()).expect("opens");
        let decoded = src.decode_next().expect("decodes").expect("a frame");
        assert!(half_size_planes(&decoded, src.size).is_none());
    }
}
