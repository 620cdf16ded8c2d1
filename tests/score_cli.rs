//! `yanimoji score`: map output against a synth file's truth. A perfect answer scores skill 1 and
//! no error, saying nothing scores skill 0, a real `map` run lands in between; frames are matched
//! by number, and bad files exit 2 naming the file and line.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn yanimoji(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).output().unwrap()
}

/// A scratch folder for a test's files, removed with everything in it when the guard is dropped.
fn scratch() -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("yanimoji-score-{}-", std::process::id())).tempdir().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A 90-frame synth sequence (1 s lead-in, then events), written in `dir`.
fn truth(dir: &Path) -> PathBuf {
    let path = dir.join("truth.jsonl");
    let out = yanimoji(&["synth", "--frames", "90", "--seed", "5", "--out", s(&path)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    path
}

/// `map`-layout lines made from the truth file: its own truth (`perfect`) or all zeros, written
/// next to it.
fn answers(truth: &Path, perfect: bool, name: &str) -> PathBuf {
    let text = std::fs::read_to_string(truth).unwrap();
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).unwrap();
            let mut weights = v["truth"].clone();
            if !perfect {
                for w in weights.as_object_mut().unwrap().values_mut() {
                    *w = Value::from(0.0);
                }
            }
            serde_json::json!({"frame": v["frame"], "t": v["t"], "weights": weights, "pose": v["pose"]})
                .to_string()
        })
        .collect();
    let path = truth.with_file_name(name);
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

/// `score --json` of `weights` against `truth`, the report written next to `weights`.
fn summary(truth: &Path, weights: &Path) -> Value {
    let json = weights.with_file_name(format!("{}.json", weights.file_name().unwrap().to_string_lossy()));
    let out = yanimoji(&[
        "score",
        "--truth",
        s(truth),
        "--weights",
        s(weights),
        "--after-lead-in",
        "--json",
        s(&json),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("S+M: mae_zero"));
    let report: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    report["summary"].clone()
}

#[test]
fn a_perfect_answer_scores_one_silence_zero_and_a_real_map_run_in_between() {
    let dir = scratch();
    let truth = truth(dir.path());
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap();
    let perfect = summary(&truth, &answers(&truth, true, "perfect.jsonl"));
    assert!(f(&perfect, "mae_zero") > 0.0, "the sequence has expressions after its lead-in: {perfect}");
    assert_eq!(f(&perfect, "mae_strong_moderate"), 0.0);
    assert_eq!(f(&perfect, "skill"), 1.0);
    assert_eq!(f(&perfect, "pose_mae_deg"), 0.0);
    let silent = summary(&truth, &answers(&truth, false, "silent.jsonl"));
    assert!(f(&silent, "skill").abs() < 1e-6, "{silent}");
    assert_eq!(f(&silent, "false_positive_rate"), 0.0);
    let mapped = dir.path().join("mapped.jsonl");
    let out = yanimoji(&["map", "--in", s(&truth), "--out", s(&mapped), "--mapper", "solve"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let real = summary(&truth, &mapped);
    assert!(f(&real, "skill") > 0.5 && f(&real, "skill") < 1.0, "{real}");
}

#[test]
fn a_bad_line_or_no_common_frame_exits_2_naming_the_file() {
    let dir = scratch();
    let truth = truth(dir.path());
    let bad = dir.path().join("bad.jsonl");
    std::fs::write(
        &bad,
        "{\"frame\":0,\"t\":0,\"weights\":{\"JawOpen\":1e39},\"pose\":{\"yaw\":0,\"pitch\":0,\"roll\":0}}\n",
    )
    .unwrap();
    let out = yanimoji(&["score", "--truth", s(&truth), "--weights", s(&bad)]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.jsonl") && err.contains(":1") && err.contains("JawOpen"), "{err}");
    let unknown = dir.path().join("unknown.jsonl");
    std::fs::write(
        &unknown,
        "{\"frame\":0,\"t\":0,\"weights\":{\"Grin\":1},\"pose\":{\"yaw\":0,\"pitch\":0,\"roll\":0}}\n",
    )
    .unwrap();
    let out = yanimoji(&["score", "--truth", s(&truth), "--weights", s(&unknown)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown blendshape `Grin`"));
    let far = dir.path().join("far.jsonl");
    std::fs::write(
        &far,
        "{\"frame\":9999,\"t\":0,\"weights\":{},\"pose\":{\"yaw\":0,\"pitch\":0,\"roll\":0}}\n",
    )
    .unwrap();
    let out = yanimoji(&["score", "--truth", s(&truth), "--weights", s(&far)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no frame number in common"));
}
