//! `yanimoji map --in` an OpenFace 2.0 `FeatureExtraction` CSV: a file written to the published
//! header layout (spaces after commas, extra columns) from a synth sequence maps exactly as the
//! sequence's JSON Lines do; a `success` 0 row is skipped with a warning; a header without the
//! landmark columns is refused by name.

mod cli_support;

use cli_support::{run, temp_dir};

use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::Value;

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn map(input: &Path, output: &Path) -> Output {
    run(&["map", "--in", input.to_str().unwrap(), "--out", output.to_str().unwrap()])
}

/// OpenFace's header (wiki, "Output Format"), abridged where it only repeats: the columns before
/// the landmarks, the 2-D landmarks, some 3-D ones and an action unit after them.
fn header() -> String {
    let mut names: Vec<String> =
        ["frame", "face_id", "timestamp", "confidence", "success"].map(String::from).into();
    for eye in 0..2 {
        names.extend(["x", "y", "z"].map(|a| format!("gaze_{eye}_{a}")));
    }
    names.extend(["gaze_angle_x", "gaze_angle_y"].map(String::from));
    names.extend(["pose_Tx", "pose_Ty", "pose_Tz", "pose_Rx", "pose_Ry", "pose_Rz"].map(String::from));
    names.extend((0..68).map(|i| format!("x_{i}")));
    names.extend((0..68).map(|i| format!("y_{i}")));
    names.extend((0..68).map(|i| format!("X_{i}")));
    names.extend(["AU01_r", "AU45_c"].map(String::from));
    names.join(", ")
}

/// One OpenFace row: `frame` 1-based as OpenFace counts, the extra columns filled with numbers
/// that must not matter.
fn row(frame: usize, t: &str, success: u8, points: &[[f64; 2]]) -> String {
    let mut v = vec![frame.to_string(), "0".into(), t.to_owned(), "0.98".into(), success.to_string()];
    v.extend((0..14).map(|i| format!("{}", 0.1 * i as f64)));
    v.extend(points.iter().map(|p| p[0].to_string()));
    v.extend(points.iter().map(|p| p[1].to_string()));
    v.extend((0..68).map(|i| format!("{}", -3.5 * i as f64)));
    v.extend(["1.25".to_owned(), "0".to_owned()]);
    v.join(", ")
}

/// A synth sequence and its rows as OpenFace would write them.
fn synth_and_rows(dir: &Path) -> (PathBuf, Vec<String>) {
    let input = dir.join("seq.jsonl");
    let out =
        run(&["synth", "--frames", "60", "--fps", "30", "--seed", "11", "--out", input.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let rows = std::fs::read_to_string(&input)
        .unwrap()
        .lines()
        .enumerate()
        .map(|(i, line)| {
            let v: Value = serde_json::from_str(line).unwrap();
            let points: Vec<[f64; 2]> = serde_json::from_value(v["landmarks"].clone()).unwrap();
            assert_eq!(points.len(), 68);
            row(i + 1, &v["t"].to_string(), 1, &points)
        })
        .collect();
    (input, rows)
}

fn lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// The two mappings agree on every frame's time, weights and pose; OpenFace counts frames from 1.
fn assert_same_mapping(from_jsonl: &[Value], from_csv: &[Value]) {
    assert_eq!(from_jsonl.len(), from_csv.len());
    for (a, b) in from_jsonl.iter().zip(from_csv) {
        assert_eq!(b["frame"].as_u64().unwrap(), a["frame"].as_u64().unwrap() + 1);
        assert_eq!(a["t"], b["t"]);
        assert_eq!(a["weights"], b["weights"], "t = {}", a["t"]);
        assert_eq!(a["pose"], b["pose"], "t = {}", a["t"]);
    }
}

#[test]
fn an_openface_csv_maps_as_the_same_landmarks_in_json_lines_do() {
    let dir = temp_dir("same");
    let (input, rows) = synth_and_rows(dir.path());
    let csv = dir.path().join("openface.csv");
    std::fs::write(&csv, format!("{}\n{}\n", header(), rows.join("\n"))).unwrap();
    let (a, b) = (dir.path().join("a.jsonl"), dir.path().join("b.jsonl"));
    let out = map(&input, &a);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let out = map(&csv, &b);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
    let (from_jsonl, from_csv) = (lines(&a), lines(&b));
    assert_same_mapping(&from_jsonl, &from_csv);
    assert!(
        from_csv.iter().any(|l| l["weights"]
            .as_object()
            .unwrap()
            .values()
            .any(|w| w.as_f64().unwrap() > 0.1)),
        "the sequence has expressions"
    );
    // Found by its header too, whatever the name.
    let renamed = dir.path().join("openface.txt");
    std::fs::copy(&csv, &renamed).unwrap();
    let c = dir.path().join("c.jsonl");
    let out = map(&renamed, &c);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(std::fs::read(&b).unwrap(), std::fs::read(&c).unwrap());
}

#[test]
fn a_row_openface_lost_is_skipped_with_a_warning() {
    let dir = temp_dir("lost");
    let (_, rows) = synth_and_rows(dir.path());
    let clean = dir.path().join("clean.csv");
    std::fs::write(&clean, format!("{}\n{}\n", header(), rows.join("\n"))).unwrap();
    // A lost frame between frames 40 and 41 (t 1.3333 s and 1.3667 s): OpenFace writes zeros.
    let mut with_lost = rows.clone();
    with_lost.insert(40, row(999, "1.35", 0, &[[0.0, 0.0]; 68]));
    let lost = dir.path().join("lost.csv");
    std::fs::write(&lost, format!("{}\n{}\n", header(), with_lost.join("\n"))).unwrap();
    let (a, b) = (dir.path().join("a.jsonl"), dir.path().join("b.jsonl"));
    assert_eq!(map(&clean, &a).status.code(), Some(0));
    let out = map(&lost, &b);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let expected = format!(
        "warning: skipped {}:42: frame 999: OpenFace did not track a face (success 0",
        lost.display()
    );
    assert!(err.contains(&expected), "{err}");
    assert!(err.contains("1 the tracker lost"), "{err}");
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "the lost row changes nothing");
}

#[test]
fn a_header_without_the_landmark_columns_is_an_error_naming_the_file() {
    let dir = temp_dir("header");
    let csv = dir.path().join("pose_only.csv");
    std::fs::write(&csv, "frame, face_id, timestamp, confidence, success, pose_Rx\n1, 0, 0, 0.9, 1, 0.1\n")
        .unwrap();
    let output = dir.path().join("out.jsonl");
    let out = map(&csv, &output);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("{}: line 1:", csv.display())) && err.contains("x_0"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!output.exists());
}
