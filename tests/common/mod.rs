//! Helpers shared by the integration tests: scratch directories and stand-in image producers.
#![allow(dead_code)]

use std::path::Path;

use yanimoji::golden::{self, Case, GoldenError};

/// A fresh, empty scratch directory named after `tag`, removed with everything in it when the
/// returned guard is dropped, also when the test fails: keep the guard (`let dir = temp_dir(..);`)
/// for as long as the directory is used, through `dir.path()`.
pub fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("yanimoji-test-{tag}-{}-", std::process::id()))
        .tempdir()
        .unwrap()
}

/// Draws a disc whose brightness depends on the case name and on `gain`.
pub fn disc_producer(gain: f32) -> impl Fn(&Case, &Path) -> Result<(), GoldenError> + Sync {
    move |case: &Case, out: &Path| {
        let base = if case.name.starts_with("bright") { 240.0 } else { 160.0 };
        let [w, h] = case.size;
        let px: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                let (x, y) = ((i % w) as f32 - 16.0, (i / w) as f32 - 16.0);
                let v = if x * x + y * y < 100.0 { (base * gain).min(255.0) as u8 } else { 10 };
                [v, v, v, 255]
            })
            .collect();
        let bytes = golden::encode_png(w, h, &px)?;
        std::fs::write(out, bytes).map_err(|source| GoldenError::Io { path: out.to_path_buf(), source })
    }
}
