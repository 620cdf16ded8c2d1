//! `-` as an output: every text output (map, fit, fit-detector, roundtrip's JSON, CSV and
//! detections, score's JSON) goes to standard output, with the command's own summary moved to
//! standard error; binary outputs and two outputs on `-` are refused; no file named `-` appears.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::temp_dir;

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).current_dir(dir).args(args).output().unwrap()
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn text_outputs_go_to_standard_output() {
    let dir = temp_dir("stdout-text");
    let synth = run_in(dir.path(), &["synth", "--frames", "35", "--out", "frames.jsonl"]);
    assert!(synth.status.success(), "{}", text(&synth.stderr));

    let map = run_in(dir.path(), &["map", "--in", "frames.jsonl", "--out", "-"]);
    assert!(map.status.success(), "{}", text(&map.stderr));
    let lines: Vec<serde_json::Value> =
        text(&map.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 35, "one JSON line per frame on standard output");
    assert!(lines[0].get("weights").is_some());

    let calibration =
        run_in(dir.path(), &["map", "--in", "frames.jsonl", "--out", "w.jsonl", "--save-calibration", "-"]);
    assert!(calibration.status.success(), "{}", text(&calibration.stderr));
    let value: serde_json::Value = serde_json::from_slice(&calibration.stdout).unwrap();
    assert!(value.get("neutral").is_some(), "the calibration JSON on standard output");

    let fit = run_in(dir.path(), &["fit", "--unfitted", "--out", "-"]);
    assert!(fit.status.success(), "{}", text(&fit.stderr));
    let profile: serde_json::Value = serde_json::from_slice(&fit.stdout).unwrap();
    assert!(profile.get("bias").is_some(), "only the profile on standard output");
    assert!(text(&fit.stderr).contains("fit: the unfitted default profile"), "the summary on stderr");

    let roundtrip = run_in(dir.path(), &["roundtrip", "--count", "4", "--json", "-"]);
    assert!(roundtrip.status.success(), "{}", text(&roundtrip.stderr));
    let report: serde_json::Value = serde_json::from_slice(&roundtrip.stdout).unwrap();
    assert!(report.is_object(), "only the JSON report on standard output (the table on stderr)");

    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(!names.iter().any(|n| n == "-" || n.ends_with(".tmp")), "no file named `-`: {names:?}");
}

#[test]
fn binary_outputs_and_two_outputs_on_dash_are_refused() {
    let dir = temp_dir("stdout-refused");
    for (args, expect) in [
        (vec!["avatar", "build", "--out", "-"], "binary"),
        (vec!["synth", "--out", "f.jsonl", "--plot", "-"], "binary"),
        (vec!["roundtrip", "--count", "4", "--plot", "-"], "binary"),
        (vec!["roundtrip", "--count", "4", "--json", "-", "--csv", "-"], "only one output"),
    ] {
        let out = run_in(dir.path(), &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = text(&out.stderr);
        assert!(stderr.contains(expect) && stderr.contains('-'), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?} printed nothing");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing written");
}
