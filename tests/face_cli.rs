//! `yanimoji synth` end to end: bad input exits 2 and writes nothing; good input writes the
//! documented JSON Lines, single-frame formats and plots, byte-identically for a seed.

use std::path::Path;
use std::process::{Command, Output};

fn synth(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji"))
        .arg("synth")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

/// A scratch folder, removed with everything in it when the guard is dropped.
fn scratch(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("yanimoji-face-cli-{tag}-{}-", std::process::id()))
        .tempdir()
        .unwrap()
}

fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn bad_input_exits_2_and_leaves_no_file() {
    let dir = scratch("bad");
    let out = dir.path().join("out.jsonl");
    let plot = dir.path().join("plot.png");
    let cases: &[&[&str]] = &[
        &["--preset", "grin"],
        &["--weights", "NotAShape=1"],
        &["--weights", "JawOpen=1.5"],
        &["--noise-px", "NaN"],
        &["--noise-px", "-1"],
        &["--frames", "0"],
        &["--frames", "10", "--fps", "0"],
        &["--frames", "10", "--fps", "-30"],
        &["--frames", "2", "--format", "pts"],
        &["--yaw", "NaN"],
        &["--avatar", "/nonexistent/head.glb"],
    ];
    for case in cases {
        let mut args: Vec<&str> = case.to_vec();
        args.extend(["--out", path_str(&out), "--plot", path_str(&plot)]);
        let result = synth(&args);
        assert_eq!(result.status.code(), Some(2), "{case:?}: {}", String::from_utf8_lossy(&result.stderr));
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert!(stderr.starts_with("error: "), "{case:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{case:?}: {stderr}");
        assert!(!out.exists() && !plot.exists(), "{case:?} left a file");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "no temporary files either");
}

#[test]
fn jsonl_has_one_documented_record_per_frame_and_is_byte_identical_per_seed() {
    let dir = scratch("jsonl");
    let run = |name: &str, seed: &str| {
        let out = dir.path().join(name);
        let args =
            ["--frames", "45", "--fps", "30", "--seed", seed, "--noise-px", "0.5", "--identity", "random"];
        let mut args = args.to_vec();
        args.extend(["--out", path_str(&out)]);
        let result = synth(&args);
        assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
        std::fs::read(out).unwrap()
    };
    let (a, b, c) = (run("a.jsonl", "7"), run("b.jsonl", "7"), run("c.jsonl", "8"));
    assert_eq!(a, b, "same seed, same bytes");
    assert_ne!(a, c);
    let text = String::from_utf8(a).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 45);
    for (i, line) in lines.iter().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(v["frame"], i);
        assert!((v["t"].as_f64().unwrap() - i as f64 / 30.0).abs() < 1e-9);
        assert_eq!(v["landmarks"].as_array().unwrap().len(), 68);
        assert_eq!(v["truth"].as_object().unwrap().len(), 51);
        for key in ["yaw", "pitch", "roll"] {
            assert!(v["pose"][key].is_number());
        }
    }
    // Stdout is the same stream.
    let stdout =
        synth(&["--frames", "45", "--fps", "30", "--seed", "7", "--noise-px", "0.5", "--identity", "random"]);
    assert_eq!(String::from_utf8(stdout.stdout).unwrap(), text);
}

#[test]
fn single_frame_formats_and_plots() {
    let dir = scratch("formats");
    let pts = dir.path().join("smile.pts");
    let plot = dir.path().join("smile.png");
    let result =
        synth(&["--preset", "smile", "--format", "pts", "--out", path_str(&pts), "--plot", path_str(&plot)]);
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
    let landmarks = yanimoji::landmarks::read_file(&pts).unwrap();
    assert!(landmarks.point(48).y < landmarks.point(57).y);
    assert!(std::fs::read(&plot).unwrap().starts_with(b"\x89PNG"));
    let fr = synth(&["--preset", "neutral", "--format", "face_recognition"]);
    let v: serde_json::Value = serde_json::from_slice(&fr.stdout).unwrap();
    assert_eq!(v["chin"].as_array().unwrap().len(), 17);
    assert_eq!(v["top_lip"].as_array().unwrap().len(), 12);
}
