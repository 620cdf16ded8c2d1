//! Writing results: atomic file replacement shared by every writer, weight curves for animation
//! tools, images, and text labels for pictures.

pub mod animation;
pub mod atomic;
pub mod curves;
pub mod distinct;
pub mod exr;
pub mod png;
pub mod text;
pub mod video;
