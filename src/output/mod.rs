//! Writing results to disk: atomic file replacement shared by every writer.

pub mod atomic;
