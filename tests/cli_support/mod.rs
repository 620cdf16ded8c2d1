//! Running the built `yanimoji` from a test: a fresh scratch folder per test, the command, and
//! its success.
#![allow(dead_code)]

use std::process::{Command, Output};

/// An empty folder for test `name`, named after this test binary, removed with everything in it
/// when the returned guard is dropped, also when the test fails: keep the guard
/// (`let dir = temp_dir(..);`) for as long as the folder is used, through `dir.path()`.
pub fn temp_dir(name: &str) -> tempfile::TempDir {
    let binary = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "test".to_owned());
    let prefix = format!("yanimoji-{binary}-{}-{name}-", std::process::id());
    tempfile::Builder::new().prefix(&prefix).tempdir().unwrap()
}

/// `yanimoji ARGS`, its output captured.
pub fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).output().expect("the binary runs")
}

/// Asserts that the command exited 0, showing its stderr otherwise.
pub fn ok(out: &Output) {
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
}
