//! One interface over video files and image folders.

use std::path::{Path, PathBuf};

use crate::error::VideoError;
use crate::frame::{Frame, FrameSize};
use crate::image_folder::ImageFolder;
use crate::video_file::VideoFile;

/// Options of frame input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VideoOptions {
    /// Downscale so the long side is at most this many pixels (never upscale). Default 640;
    /// `None` keeps the native size.
    pub max_long_side: Option<u32>,
    /// Stop after this many frames. Default: all.
    pub max_frames: Option<usize>,
    /// Refuse frames larger than this many pixels (a corrupt header, not a video). Default 2²⁶.
    pub max_pixels: u64,
    /// Let FFmpeg open any container with any protocol. Default `false`: only local files, and
    /// only the video containers of [`crate::ALLOWED_DEMUXERS`], so a "video" that is
    /// an HLS or concat playlist cannot make FFmpeg read other files or URLs.
    pub allow_any_demuxer: bool,
}

impl Default for VideoOptions {
    fn default() -> Self {
        Self {
            max_long_side: Some(640),
            max_frames: None,
            max_pixels: 1 << 26,
            allow_any_demuxer: false,
        }
    }
}

/// What an input path is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A video file (FFmpeg decodes it).
    VideoFile,
    /// A folder of images.
    ImageFolder,
}

/// A stream of frames in order; `next_frame` returns `Ok(None)` at the end.
pub trait FrameSource {
    /// The input.
    fn path(&self) -> &Path;
    /// The working size of the frames (after downscaling).
    fn size(&self) -> FrameSize;
    /// The next frame, `Ok(None)` at the end.
    fn next_frame(&mut self) -> Result<Option<Frame>, VideoError>;
    /// Moves past the next frame without making its pixels (a frame nobody needs); `Ok(false)`
    /// at the end. The frames after it are the same as without the skip. By default it makes the frame and drops it.
    fn skip_frame(&mut self) -> Result<bool, VideoError> {
        self.next_frame().map(|f| f.is_some())
    }
    /// The next frame at about half the working size each way (its `size` says which), for
    /// statistics of the whole frame such as shot detection, which need not pay for a
    /// full-size colour conversion; `Ok(None)` at the end. By default the full-size frame.
    fn next_preview(&mut self) -> Result<Option<Frame>, VideoError> {
        self.next_frame()
    }
    /// One decode for both uses: the next frame's preview (as [`FrameSource::next_preview`]
    /// gives it) and, when `wants_full` says so on seeing that preview, its working-size frame
    /// too (the miner's single pass: every frame feeds the shot detector, about one in four is
    /// SIFT'd). `Ok(None)` at the end. By default the full-size frame is its own preview.
    fn next_scanned(&mut self, wants_full: &mut dyn FnMut(&Frame) -> bool) -> Result<Option<ScannedFrame>, VideoError> {
        let Some(frame) = self.next_frame()? else {
            return Ok(None);
        };
        let full = wants_full(&frame).then(|| frame.clone());
        Ok(Some(ScannedFrame { preview: frame, full }))
    }
}

/// One frame from [`FrameSource::next_scanned`].
pub struct ScannedFrame {
    /// The frame at about half the working size (or the working size: see the source).
    pub preview: Frame,
    /// The frame at the working size, when it was wanted.
    pub full: Option<Frame>,
}

/// Opens a video file or an image folder.
pub fn open_input(path: &Path, options: &VideoOptions) -> Result<Box<dyn FrameSource>, VideoError> {
    Ok(match input_kind(path)? {
        InputKind::ImageFolder => Box::new(ImageFolder::open(path, options)?),
        InputKind::VideoFile => Box::new(VideoFile::open(path, options)?),
    })
}

/// What `path` is: a folder of images or a (supposed) video file.
pub fn input_kind(path: &Path) -> Result<InputKind, VideoError> {
    let meta = std::fs::metadata(path).map_err(|_| VideoError::Missing {
        path: PathBuf::from(path),
    })?;
    if meta.is_dir() {
        return Ok(InputKind::ImageFolder);
    }
    if meta.len() == 0 {
        return Err(VideoError::Empty {
            path: PathBuf::from(path),
        });
    }
    Ok(InputKind::VideoFile)
}

pub(crate) fn check_size(path: &Path, width: u32, height: u32, options: &VideoOptions) -> Result<(), VideoError> {
    if width < 16 || height < 16 || u64::from(width) * u64::from(height) > options.max_pixels {
        return Err(VideoError::AbsurdSize {
            path: PathBuf::from(path),
            width,
            height,
        });
    }
    Ok(())
}
