//! Flag combinations that would be silently ignored are said: `--tonemap filmic` with an `.exr`
//! and `--exr-float` with a `.png` warn (the render still runs), and a blendshape or target
//! named twice in `--weights` is an error (exit 2, nothing written), since which value was
//! meant is ambiguous.

mod common;

use std::process::{Command, Output};

use common::temp_dir;

fn yanimoji(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn ignored_format_flags_warn() {
    let dir = temp_dir("flag-warnings");
    let exr = dir.path().join("x.exr");
    let out = yanimoji(&["render", "--size", "8x8", "--tonemap", "filmic", "--out", exr.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("warning: --tonemap filmic is ignored for .exr"), "{}", stderr(&out));
    let png = dir.path().join("x.png");
    let out = yanimoji(&["render", "--size", "8x8", "--exr-float", "--out", png.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("warning: --exr-float is ignored for PNG"), "{}", stderr(&out));
    // Used as meant: no warning.
    let out = yanimoji(&["render", "--size", "8x8", "--exr-float", "--out", exr.to_str().unwrap()]);
    assert!(out.status.success() && !stderr(&out).contains("warning"), "{}", stderr(&out));
}

#[test]
fn a_weight_given_twice_is_an_error() {
    let dir = temp_dir("flag-duplicates");
    let png = dir.path().join("x.png");
    for (weights, expect) in [
        ("JawOpen=0.2,JawOpen=0.9", "JawOpen"),
        ("jawOpen=0.2,JawOpen=0.9", "give each blendshape once"),
        ("0=0.5,0=1", "target 0 again"),
    ] {
        let out =
            yanimoji(&["render", "--size", "8x8", "--weights", weights, "--out", png.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{weights}: {}", stderr(&out));
        assert!(stderr(&out).contains(expect), "{weights}: {}", stderr(&out));
    }
    let out = yanimoji(&["synth", "--weights", "JawOpen=0.2,JawOpen=0.9", "--out", "-"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(out.stdout.is_empty());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing written");
}
