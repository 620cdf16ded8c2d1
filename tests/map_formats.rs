//! `yanimoji map --format`: the Live Link Face CSV and the ARKit JSON of a run say, column by
//! column, what the JSON Lines of the same run say (weights under their ARKit names, head angles in
//! radians, timecodes that read back to `t`).

mod cli_support;

use cli_support::{ok, run, temp_dir};

use std::path::Path;

use serde_json::Value;
use yanimoji::output::curves::livelink::{self, parse_timecode};
use yanimoji::output::curves::ARKIT_LOCATIONS;
use yanimoji::Blendshape;

/// A 75-frame, 30 fps synth sequence with head motion and expressions, mapped to `format`.
fn mapped(dir: &Path, format: &str) -> String {
    let input = dir.join("seq.jsonl");
    if !input.exists() {
        ok(&run(&[
            "synth",
            "--frames",
            "75",
            "--fps",
            "30",
            "--seed",
            "7",
            "--out",
            input.to_str().unwrap(),
        ]));
    }
    let out = dir.join(format!("out.{format}"));
    ok(&run(&["map", "--in", input.to_str().unwrap(), "--out", out.to_str().unwrap(), "--format", format]));
    std::fs::read_to_string(out).unwrap()
}

fn jsonl(dir: &Path) -> Vec<Value> {
    mapped(dir, "jsonl").lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// The JSONL weight of the ARKit location `name` (0 for tongueOut).
fn weight(line: &Value, name: &str) -> f64 {
    match Blendshape::from_name(name) {
        Some(shape) => line["weights"][shape.seed_name()].as_f64().unwrap(),
        None => 0.0,
    }
}

fn radians(line: &Value, angle: &str) -> f64 {
    line["pose"][angle].as_f64().unwrap().to_radians()
}

#[test]
fn the_live_link_face_csv_says_what_the_jsonl_says() {
    let dir = temp_dir("csv");
    let lines = jsonl(dir.path());
    let csv = mapped(dir.path(), "livelink-csv");
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows[0], livelink::header());
    assert_eq!(rows.len() - 1, lines.len());
    assert_eq!(lines.len(), 75);
    let mut moved = 0;
    for (row, line) in rows[1..].iter().zip(&lines) {
        assert_eq!(row.len(), 63);
        let t = line["t"].as_f64().unwrap();
        let back = parse_timecode(row[0], 30).unwrap_or_else(|| panic!("timecode {}", row[0]));
        assert!((back - t).abs() <= 0.5 / 30_000.0 + 1e-9, "{} for t = {t}", row[0]);
        assert!(row[0].ends_with(".000"), "30 fps frames fall on whole frames: {}", row[0]);
        assert_eq!(row[1], "61");
        for (i, name) in ARKIT_LOCATIONS.iter().enumerate() {
            let value: f64 = row[2 + i].parse().unwrap();
            assert_eq!(value as f32, weight(line, name) as f32, "{name} at t = {t}");
            moved += usize::from(value > 0.0);
        }
        for (column, angle) in [(54, "yaw"), (55, "pitch"), (56, "roll")] {
            let value: f64 = row[column].parse().unwrap();
            assert!((value - radians(line, angle)).abs() < 1e-6, "{angle} at t = {t}");
        }
        assert!(row[57..].iter().all(|v| *v == "0"), "eye angles are 0");
    }
    assert!(moved > 20, "the sequence moves the face ({moved} non-zero weights)");
    let yaws: Vec<f64> = lines.iter().map(|l| l["pose"]["yaw"].as_f64().unwrap()).collect();
    assert!(yaws.iter().any(|y| y.abs() > 1.0), "the head turns");
}

#[test]
fn the_arkit_json_says_what_the_jsonl_says() {
    let dir = temp_dir("json");
    let lines = jsonl(dir.path());
    let doc: Value = serde_json::from_str(&mapped(dir.path(), "arkit-json")).unwrap();
    assert_eq!(doc["format"], "yanimoji-arkit");
    assert_eq!(doc["angleUnit"], "radians");
    let frames = doc["frames"].as_array().unwrap();
    assert_eq!(frames.len(), lines.len());
    for (frame, line) in frames.iter().zip(&lines) {
        assert_eq!(frame["frame"], line["frame"]);
        assert_eq!(frame["t"], line["t"]);
        let shapes = frame["blendShapes"].as_object().unwrap();
        assert_eq!(shapes.len(), 52);
        for name in ARKIT_LOCATIONS {
            assert_eq!(shapes[name].as_f64().unwrap() as f32, weight(line, name) as f32, "{name}");
        }
        for angle in ["yaw", "pitch", "roll"] {
            let value = frame["headRotation"][angle].as_f64().unwrap();
            assert!((value - radians(line, angle)).abs() < 1e-6, "{angle}");
        }
    }
}

#[test]
fn a_timecode_rate_can_be_given_and_zero_is_refused() {
    let dir = temp_dir("fps");
    let input = dir.path().join("seq.jsonl");
    ok(&run(&["synth", "--frames", "40", "--fps", "30", "--seed", "3", "--out", input.to_str().unwrap()]));
    let out = dir.path().join("take.csv");
    let args = |fps: &str| {
        run(&[
            "map",
            "--in",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--format",
            "livelink-csv",
            "--timecode-fps",
            fps,
        ])
    };
    ok(&args("60"));
    let csv = std::fs::read_to_string(&out).unwrap();
    let second: Vec<&str> = csv.lines().nth(2).unwrap().split(',').collect();
    assert_eq!(second[0], "00:00:00:02.000", "frame 1 at 30 fps is frame 2 at 60");
    std::fs::remove_file(&out).unwrap();
    let refused = args("0");
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--timecode-fps"));
    assert!(!out.exists(), "no output after an error");
}
