//! Writing results: atomic file replacement shared by every writer, and text labels for pictures.

pub mod atomic;
pub mod distinct;
pub mod exr;
pub mod png;
pub mod text;
