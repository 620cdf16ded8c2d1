//! Scratch directories for the unit tests: removed with everything in them when the guard drops,
//! also when the test panics.

/// A fresh, empty directory `$TMPDIR/yanimoji-TAG-PID-…`; keep the guard while it is used.
pub(crate) fn scratch_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("yanimoji-{tag}-{}-", std::process::id()))
        .tempdir()
        .expect("a scratch directory under the system's temporary directory")
}
