//! Writing results: EXR and PNG images of a film, animated previews and video, weight curves for
//! animation tools, and text labels for pictures, all through one atomic file replacement.

pub mod animation;
pub mod atomic;
pub mod curves;
pub mod distinct;
pub mod exr;
pub mod png;
mod temporaries;
pub mod text;
pub mod video;
