//! Reading what a user hands us, assuming it may be hostile: bounded reads of regular files only,
//! numbers checked once, after narrowing, and JSON objects that name each key once.

pub mod bounded;
mod file_error;
pub mod json;
pub mod number;
pub mod picture;

pub use bounded::{read_bytes, read_text, special_kind, Cap};
pub use file_error::FileError;
