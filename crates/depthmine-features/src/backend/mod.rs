//! SIFT implementations behind one call.

#[cfg(feature = "kornia")]
pub mod kornia;
#[cfg(feature = "opencv")]
pub mod opencv;
