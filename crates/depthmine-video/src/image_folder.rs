//! A folder of images as a video: files with an image extension, in name order.

use std::path::{Path, PathBuf};

use image::imageops::FilterType;

use crate::error::VideoError;
use crate::frame::{Frame, FrameSize};
use crate::source::{check_size, FrameSource, VideoOptions};

const EXTENSIONS: [&str; 7] = ["png", "jpg", "jpeg", "ppm", "pgm", "tif", "tiff"];

pub struct ImageFolder {
    path: PathBuf,
    files: Vec<PathBuf>,
    next: usize,
    native: FrameSize,
    size: FrameSize,
    options: VideoOptions,
}

impl ImageFolder {
    pub fn open(path: &Path, options: &VideoOptions) -> Result<Self, VideoError> {
        let io = |e: std::io::Error| VideoError::Io {
            path: PathBuf::from(path),
            message: e.to_string(),
        };
        let mut files: Vec<PathBuf> = std::fs::read_dir(path)
            .map_err(io)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.is_file()
                    && p.extension()
                        .and_then(|e| e.to_str())
                        .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
            })
            .collect();
        files.sort();
        let first = files.first().ok_or_else(|| VideoError::Open {
            path: PathBuf::from(path),
            message: "the folder holds no images (png, jpg, ppm, pgm, tif)".into(),
        })?;
        let (w, h) = image::image_dimensions(first).map_err(|e| VideoError::Image {
            path: first.clone(),
            message: e.to_string(),
        })?;
        check_size(first, w, h, options)?;
        let native = FrameSize { width: w, height: h };
        Ok(Self {
            path: PathBuf::from(path),
            files,
            next: 0,
            native,
            size: native.fit_long_side(options.max_long_side),
            options: *options,
        })
    }
}

impl FrameSource for ImageFolder {
    fn path(&self) -> &Path {
        &self.path
    }

    fn size(&self) -> FrameSize {
        self.size
    }

    fn next_frame(&mut self) -> Result<Option<Frame>, VideoError> {
        if self.next >= self.files.len() || self.options.max_frames.is_some_and(|m| self.next >= m) {
            return Ok(None);
        }
        let file = &self.files[self.next];
        let img = image::open(file)
            .map_err(|e| VideoError::Image {
                path: file.clone(),
                message: e.to_string(),
            })?
            .to_rgb8();
        if (img.width(), img.height()) != (self.native.width, self.native.height) {
            return Err(VideoError::Image {
                path: file.clone(),
                message: format!(
                    "{}×{} differs from the folder's first image ({}×{})",
                    img.width(),
                    img.height(),
                    self.native.width,
                    self.native.height
                ),
            });
        }
        let img = if self.size != self.native {
            image::imageops::resize(&img, self.size.width, self.size.height, FilterType::Triangle)
        } else {
            img
        };
        let frame = Frame {
            index: self.next,
            size: self.size,
            rgb: img.into_raw(),
            time_s: None,
        };
        self.next += 1;
        Ok(Some(frame))
    }
}
