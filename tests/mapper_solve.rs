//! `map --mapper solve` end to end through the binary: a generated sequence with a random
//! identity is calibrated on its lead-in and every later frame's weights and pose come back close
//! to the generator's truth.

mod common;

use std::process::Command;

fn yanimoji(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

#[test]
fn solve_recovers_a_generated_sequence() {
    let dir = common::temp_dir("solve");
    let (frames, mapped) = (dir.join("frames.jsonl"), dir.join("mapped.jsonl"));
    let synth = yanimoji(&[
        "synth",
        "--frames",
        "120",
        "--seed",
        "5",
        "--identity",
        "random",
        "--out",
        frames.to_str().unwrap(),
    ]);
    assert!(synth.status.success(), "{}", String::from_utf8_lossy(&synth.stderr));
    let map = yanimoji(&[
        "map",
        "--in",
        frames.to_str().unwrap(),
        "--mapper",
        "solve",
        "--out",
        mapped.to_str().unwrap(),
    ]);
    assert!(map.status.success(), "{}", String::from_utf8_lossy(&map.stderr));
    let truth: Vec<serde_json::Value> =
        std::fs::read_to_string(&frames).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let got: Vec<serde_json::Value> =
        std::fs::read_to_string(&mapped).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(truth.len(), got.len());
    let (mut weight_error, mut pose_error, mut n) = (0.0, 0.0, 0.0);
    let mut active = 0;
    for (t, g) in truth.iter().zip(&got).skip(30) {
        for (name, w) in t["truth"].as_object().unwrap() {
            let (w, r) = (w.as_f64().unwrap(), g["weights"][name].as_f64().unwrap());
            weight_error += (w - r).abs() / 51.0;
            active += usize::from(w > 0.2);
        }
        for axis in ["yaw", "pitch", "roll"] {
            pose_error += (t["pose"][axis].as_f64().unwrap() - g["pose"][axis].as_f64().unwrap()).abs() / 3.0;
        }
        n += 1.0;
    }
    assert!(active > 10, "the sequence has expressions to recover ({active})");
    assert!(weight_error / n < 0.02, "mean weight error {}", weight_error / n);
    assert!(pose_error / n < 0.5, "mean pose error {}°", pose_error / n);
    std::fs::remove_dir_all(&dir).unwrap();
}
