//! Running the built `yanimoji` from a test: a fresh scratch folder per test, the command, and
//! its success.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// An empty folder for test `name`, unique to this test binary and process.
pub fn temp_dir(name: &str) -> PathBuf {
    let binary = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "test".to_owned());
    let dir = std::env::temp_dir().join(format!("yanimoji-{binary}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `yanimoji ARGS`, its output captured.
pub fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).output().expect("the binary runs")
}

/// Asserts that the command exited 0, showing its stderr otherwise.
pub fn ok(out: &Output) {
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
}
