//! # depthmine-video
//!
//! Where frames come from (docs/architecture.md §1, "video ─► frames ─► shots"):
//!
//! ```text
//! video file (FFmpeg, in process) ─┐
//!                                   ├─► Frame (RGB8, working size, 0-based index) ─► shot boundaries
//! image folder (sorted names)   ───┘
//! ```
//!
//! Decoding is streaming: a [`FrameSource`] yields one frame at a time, so memory does not
//! grow with the video's length.

#![warn(missing_docs)]

mod error;
mod frame;
mod image_folder;
mod preview;
mod shots;
mod source;
mod video_file;

pub use error::VideoError;
pub use frame::{Frame, FrameSize};
pub use image_folder::ImageFolder;
pub use shots::{detect_shots, Shot, ShotDetector, ShotOptions};
pub use source::{open_input, FrameSource, InputKind, ScannedFrame, VideoOptions};
pub use video_file::{VideoFile, ALLOWED_DEMUXERS};
