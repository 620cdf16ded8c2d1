//! `yanimoji map` through the binary: good sequences map, every kind of bad input exits 2 naming
//! the file and line and leaves no output, a single bad frame late in a sequence is skipped.

mod cli_support;

use cli_support::{run, temp_dir};

mod mapper_common;

use std::path::Path;
use std::process::Output;

use mapper_common as face;

/// `yanimoji map --in INPUT --out OUTPUT <options>`.
fn map(input: &Path, output: &Path, options: &[&str]) -> Output {
    let mut args = vec!["map", "--in", input.to_str().unwrap(), "--out", output.to_str().unwrap()];
    args.extend(options);
    run(&args)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// 30 neutral frames (the lead-in) then `extra` frames with the jaw 20 units open, at 30 fps.
fn sequence_lines(extra: usize) -> Vec<String> {
    let open = face::project(&face::jaw_open(&face::neutral(), 20.0), 0.0, 0.0, 0.0);
    let neutral = face::frontal();
    (0..30 + extra)
        .map(|i| face::jsonl_line(i, i as f64 / 30.0, if i < 30 { &neutral } else { &open }))
        .collect()
}

fn write_lines(path: &Path, lines: &[String]) {
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

fn map_fails(dir: &Path, lines: &[String], expect_in_error: &str) {
    let input = dir.join("in.jsonl");
    let output = dir.join("out.jsonl");
    write_lines(&input, lines);
    let out = map(&input, &output, &[]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(expect_in_error), "expected `{expect_in_error}` in: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!output.exists(), "no output file after an error");
}

#[test]
fn a_sequence_maps_every_frame_deterministically() {
    let dir = temp_dir("good");
    let input = dir.path().join("in.jsonl");
    write_lines(&input, &sequence_lines(15));
    let (a, b) = (dir.path().join("a.jsonl"), dir.path().join("b.jsonl"));
    for out in [&a, &b] {
        let result = map(&input, out, &[]);
        assert_eq!(result.status.code(), Some(0), "{}", stderr(&result));
    }
    let text = std::fs::read_to_string(&a).unwrap();
    assert_eq!(text, std::fs::read_to_string(&b).unwrap(), "byte-identical runs");
    let lines: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 45);
    let first = &lines[0];
    assert_eq!(first["frame"], 0);
    assert_eq!(first["weights"].as_object().unwrap().len(), 51);
    assert_eq!(first["weights"]["JawOpen"], 0.0);
    assert!(
        first["pose"]["yaw"].is_number()
            && first["pose"]["pitch"].is_number()
            && first["pose"]["roll"].is_number()
    );
    let last = &lines[44];
    assert_eq!(last["frame"], 44);
    assert!(last["weights"]["JawOpen"].as_f64().unwrap() > 0.3, "{last}");
    // Weights keep the seed's order on output.
    assert!(text.lines().next().unwrap().contains("{\"EyeBlink_L\":0.0,\"EyeBlink_R\":0.0"));
    // The average needs three frames to reach the open jaw; One Euro and none also run.
    assert!(lines[30]["weights"]["JawOpen"].as_f64().unwrap() < last["weights"]["JawOpen"].as_f64().unwrap());
    for smooth in ["none", "one-euro"] {
        let r = map(&input, &a, &["--smooth", smooth]);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    }
}

#[test]
fn a_single_frame_needs_a_saved_calibration() {
    let dir = temp_dir("single");
    let input = dir.path().join("in.jsonl");
    write_lines(&input, &sequence_lines(1));
    let calibration = dir.path().join("calibration.json");
    let seq_out = dir.path().join("seq.jsonl");
    let r = map(&input, &seq_out, &["--save-calibration", calibration.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let smile = face::project(&face::corner_image_right(&face::neutral(), 6.0, 3.0), 0.0, 0.0, 0.0);
    let single = dir.path().join("face.json");
    std::fs::write(&single, smile.to_face_recognition_json().to_string()).unwrap();
    let out = dir.path().join("out.jsonl");
    let r = map(&single, &out, &[]);
    assert_eq!(r.status.code(), Some(2));
    assert!(stderr(&r).contains("--calibration"), "{}", stderr(&r));
    assert!(!out.exists());
    let r = map(&single, &out, &["--calibration", calibration.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let line: serde_json::Value =
        serde_json::from_str(std::fs::read_to_string(&out).unwrap().trim()).unwrap();
    assert!(line["weights"]["MouthSmile_L"].as_f64().unwrap() > 0.3, "{line}");
    assert_eq!(line["weights"]["MouthSmile_R"], 0.0);
}

#[test]
fn a_frame_with_67_points_is_an_error_naming_the_line() {
    let dir = temp_dir("67");
    let mut lines = sequence_lines(10);
    let mut short: serde_json::Value = serde_json::from_str(&lines[4]).unwrap();
    short["landmarks"].as_array_mut().unwrap().pop();
    lines[4] = short.to_string();
    map_fails(dir.path(), &lines, "in.jsonl:5: landmarks: 67 points, expected 68");
}

#[test]
fn nan_and_infinite_coordinates_are_errors_naming_the_line() {
    let dir = temp_dir("nan");
    let mut lines = sequence_lines(10);
    lines[2] = lines[2].replacen("[[", "[[NaN,1.0],[", 1).replacen("],[", "],", 1);
    map_fails(dir.path(), &lines, "in.jsonl:3:");
    let mut lines = sequence_lines(10);
    lines[5] = lines[5].replacen("[[", "[[1e999,1.0],[", 1).replacen("],[", "],", 1);
    map_fails(dir.path(), &lines, "in.jsonl:6: invalid JSON");
    // What a writer makes of an infinite float: null.
    let mut lines = sequence_lines(10);
    let mut v: serde_json::Value = serde_json::from_str(&lines[6]).unwrap();
    v["landmarks"][12] = serde_json::json!([f64::INFINITY, 2.0]);
    lines[6] = v.to_string();
    map_fails(dir.path(), &lines, "in.jsonl:7: landmarks[12]: not a pair of finite numbers");
}

#[test]
fn a_non_increasing_timestamp_in_the_lead_in_is_an_error() {
    let dir = temp_dir("time");
    let mut lines = sequence_lines(10);
    lines[9] = face::jsonl_line(9, 8.0 / 30.0, &face::frontal());
    map_fails(dir.path(), &lines, "in.jsonl:10: timestamp");
}

#[test]
fn a_sequence_shorter_than_the_calibration_window_is_an_error() {
    let dir = temp_dir("short");
    let lines: Vec<String> = sequence_lines(0).into_iter().take(29).collect();
    map_fails(dir.path(), &lines, "shorter than the 1 s calibration window");
}

#[test]
fn a_single_bad_frame_late_in_a_sequence_is_skipped_and_reported() {
    let dir = temp_dir("skip");
    let input = dir.path().join("in.jsonl");
    let output = dir.path().join("out.jsonl");
    let mut lines = sequence_lines(50);
    lines[60] = "{\"frame\": 60, \"t\": 2.0, \"landmarks\": [[1, 2]]}".into();
    write_lines(&input, &lines);
    let r = map(&input, &output, &[]);
    let err = stderr(&r);
    assert_eq!(r.status.code(), Some(0), "{err}");
    assert!(err.contains("warning: skipped") && err.contains("in.jsonl:61:"), "{err}");
    assert!(err.contains("skipped 1 bad frame"), "{err}");
    let text = std::fs::read_to_string(&output).unwrap();
    assert_eq!(text.lines().count(), 79);
    assert!(!text.contains("\"frame\":60,"));
    // Many bad frames are an error, not a silently gappy output.
    for line in lines.iter_mut().skip(40).step_by(5) {
        *line = "not json".into();
    }
    std::fs::remove_file(&output).unwrap();
    map_fails(dir.path(), &lines, "frames are bad");
}

#[test]
fn a_moving_lead_in_warns() {
    let dir = temp_dir("moving");
    let input = dir.path().join("in.jsonl");
    let output = dir.path().join("out.jsonl");
    let mut lines = sequence_lines(5);
    for (i, line) in lines.iter_mut().enumerate().take(30).skip(15) {
        // The chin drops 30 px for half the lead-in: a standard deviation of 15 px, 0.11 IOD.
        let talking = face::project(&face::jaw_open(&face::neutral(), 20.0), 0.0, 0.0, 0.0);
        *line = face::jsonl_line(i, i as f64 / 30.0, &talking);
    }
    write_lines(&input, &lines);
    let r = map(&input, &output, &[]);
    let err = stderr(&r);
    assert_eq!(r.status.code(), Some(0), "{err}");
    assert!(
        err.contains("warning") && err.contains("lead-in is not still") && err.contains("landmark 8"),
        "{err}"
    );
}

#[test]
fn a_pts_folder_is_a_sequence_and_a_bad_file_in_it_is_named() {
    let dir = temp_dir("pts");
    let folder = dir.path().join("frames");
    std::fs::create_dir_all(&folder).unwrap();
    for i in 0..31 {
        std::fs::write(folder.join(format!("frame{i:03}.pts")), face::frontal().to_pts()).unwrap();
    }
    let output = dir.path().join("out.jsonl");
    let r = map(&folder, &output, &[]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let text = std::fs::read_to_string(&output).unwrap();
    assert_eq!(text.lines().count(), 31);
    assert!(text.lines().nth(30).unwrap().starts_with("{\"frame\":30,\"t\":1.0,"));
    std::fs::write(folder.join("frame005.pts"), "version: 1\nn_points: 67\n{\n}\n").unwrap();
    let r = map(&folder, &output, &[]);
    let err = stderr(&r);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("frame005.pts") && err.contains("n_points is 67"), "{err}");
    assert!(!dir.path().join("x").exists());
}

#[test]
fn a_profile_file_is_used_and_a_bad_one_is_named() {
    let dir = temp_dir("profile");
    let input = dir.path().join("in.jsonl");
    write_lines(&input, &sequence_lines(3));
    let mut profile = yanimoji::mapper::Profile::default();
    profile.bias = 0.25;
    let good = dir.path().join("profile.json");
    std::fs::write(&good, profile.to_json_string()).unwrap();
    let output = dir.path().join("out.jsonl");
    let r = map(&input, &output, &["--profile", good.to_str().unwrap(), "--smooth", "none"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let first: serde_json::Value =
        serde_json::from_str(std::fs::read_to_string(&output).unwrap().lines().next().unwrap()).unwrap();
    // A neutral frame: every rule output is the bias C (eq. 33), held outputs stay 0.
    assert_eq!(first["weights"]["EyeBlink_L"], 0.25);
    assert_eq!(first["weights"]["MouthDimple_L"], 0.0);
    // Our extension rules are rule outputs too; with --seed-strict they are held.
    assert_eq!(first["weights"]["Puff"], 0.25);
    std::fs::remove_file(&output).unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, profile.to_json_string().replace("\"amplifier\": 1.0", "\"amplifier\": -1.0"))
        .unwrap();
    let r = map(&input, &output, &["--profile", bad.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(stderr(&r).contains("bad.json") && stderr(&r).contains("amplifier"), "{}", stderr(&r));
    assert!(!output.exists());
}

#[test]
fn seed_strict_turns_the_pose_compensation_off() {
    // A turning head: the lead-in faces the camera, then the head turns 20° while the face stays
    // neutral. The compensation keeps it neutral; the seed as written reads expressions.
    let dir = temp_dir("strict");
    let input = dir.path().join("in.jsonl");
    let lines: Vec<String> = (0..40)
        .map(|i| {
            let yaw = if i < 30 { 0.0 } else { 20.0 };
            face::jsonl_line(i, i as f64 / 30.0, &face::project(&face::neutral(), yaw, 0.0, 0.0))
        })
        .collect();
    write_lines(&input, &lines);
    let largest = |options: &[&str]| {
        let out = dir.path().join("out.jsonl");
        let r = map(&input, &out, options);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
        let text = std::fs::read_to_string(&out).unwrap();
        let last: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
        let weights = last["weights"].as_object().unwrap();
        let (name, v) = weights
            .iter()
            .map(|(k, v)| (k.clone(), v.as_f64().unwrap()))
            .fold((String::new(), 0.0), |a, b| if b.1 > a.1 { b } else { a });
        eprintln!("{options:?}: largest {name} = {v}");
        v
    };
    let (compensated, strict) =
        (largest(&["--smooth", "none"]), largest(&["--smooth", "none", "--seed-strict"]));
    // The hand-made face is projected orthographically with its own depths, the profile's are the
    // avatar's under perspective: a residue remains, a fifth of the strict reading.
    assert!(
        compensated < 0.15 && strict > 3.0 * compensated,
        "largest weight: compensated {compensated}, strict {strict}"
    );
    let r = run(&["roundtrip", "--mapper", "seed", "--seed-strict", "--count", "20", "--max-yaw", "0"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
}
