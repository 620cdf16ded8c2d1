//! Writing results to disk: atomic file replacement shared by every writer.

pub mod atomic;
pub mod exr;
pub mod png;
