//! A folder of images as a video: files with an image extension, in name order. A sequence
//! folder in the TUM layout (images in `rgb/`, as `depthmine synth` writes) reads its `rgb/`.

use std::path::{Path, PathBuf};

use image::imageops::FilterType;

use crate::error::VideoError;
use crate::frame::{Frame, FrameSize};
use crate::source::{check_size, FrameSource, VideoOptions};

const EXTENSIONS: [&str; 7] = ["png", "jpg", "jpeg", "ppm", "pgm", "tif", "tiff"];

/// A folder of images read in name order as frames.
pub struct ImageFolder {
    path: PathBuf,
    files: Vec<PathBuf>,
    next: usize,
    native: FrameSize,
    size: FrameSize,
    options: VideoOptions,
}

impl ImageFolder {
    /// Opens a folder (its `rgb/` for the TUM layout); an error when it holds no image.
    pub fn open(path: &Path, options: &VideoOptions) -> Result<Self, VideoError> {
        let mut files = image_files(path)?;
        if files.is_empty() && path.join("rgb").is_dir() {
            files = image_files(&path.join("rgb"))?;
        }
        let first = files.first().ok_or_else(|| VideoError::Open {
            path: PathBuf::from(path),
            message: "the folder holds no images (png, jpg, ppm, pgm, tif), nor an rgb/ folder of them".into(),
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

/// The image files directly in `dir`, sorted by name.
fn image_files(dir: &Path) -> Result<Vec<PathBuf>, VideoError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| VideoError::Io {
            path: PathBuf::from(dir),
            message: e.to_string(),
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
        })
        .collect();
    files.sort();
    Ok(files)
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

    fn skip_frame(&mut self) -> Result<bool, VideoError> {
        // Pass 1 has read every image; an unused one need not be read again.
        if self.next >= self.files.len() || self.options.max_frames.is_some_and(|m| self.next >= m) {
            return Ok(false);
        }
        self.next += 1;
        Ok(true)
    }
}
