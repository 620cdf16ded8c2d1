//! The detector profile end to end, on saved round-trip detections (`tests/fixtures/detect/
//! roundtrip/`, written by `roundtrip --landmarks detector --save-detections`): `fit-detector`
//! reproduces the shipped profile from the fitting seeds, and on the held-out seed the solver with
//! it beats the solver without it. No rendering, no dlib model needed.

use std::path::Path;
use std::process::{Command, Output};

fn yanimoji(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).output().unwrap()
}

/// The seeds the shipped profile is fitted on; 104 is held out.
const FITTING_SEEDS: [u32; 5] = [101, 102, 401, 402, 403];

fn saved(seed: u32) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("tests/fixtures/detect/roundtrip/seed{seed}.jsonl"));
    path.to_str().unwrap().to_owned()
}

/// A scratch folder for a test's files, removed with everything in it when the guard is dropped.
fn scratch() -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("yanimoji-profile-{}-", std::process::id())).tempdir().unwrap()
}

fn held_out(profile: &str) -> serde_json::Value {
    let dir = scratch();
    let json = dir.path().join(format!("held-out-{}", u8::from(profile == "none")));
    let out = yanimoji(&[
        "roundtrip",
        "--mapper",
        "solve",
        "--detections",
        &saved(104),
        "--count",
        "500",
        "--seed",
        "104",
        "--max-yaw",
        "25",
        "--max-pitch",
        "25",
        "--detector-profile",
        profile,
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    report["summary"].clone()
}

#[test]
fn fit_detector_on_the_fitting_seeds_reproduces_the_shipped_profile() {
    let dir = scratch();
    let out_path = dir.path().join("fit.json");
    let mut args = vec!["fit-detector".to_owned()];
    for seed in FITTING_SEEDS {
        args.extend(["--detections".to_owned(), saved(seed)]);
    }
    args.extend(["--out".to_owned(), out_path.to_str().unwrap().to_owned()]);
    let out = yanimoji(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let fitted = std::fs::read_to_string(&out_path).unwrap();
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("src/mapper/detector_profile.json"),
    )
    .unwrap();
    assert!(
        fitted == shipped,
        "src/mapper/detector_profile.json is not what fit-detector makes of seeds {FITTING_SEEDS:?}"
    );
}

#[test]
fn on_the_held_out_seed_the_profile_removes_false_expressions_and_most_of_the_pose_error() {
    let without = held_out("none");
    let profile_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/mapper/detector_profile.json");
    let profiled = held_out(profile_path.to_str().unwrap());
    let f = |s: &serde_json::Value, k: &str| s[k].as_f64().unwrap();
    // Without the profile the solver explains the detector's errors as expressions.
    assert!(f(&without, "skill") < -1.0, "{without}");
    assert!(f(&without, "false_positive_rate") > 0.1, "{without}");
    assert!(f(&profiled, "skill") > 0.0, "{profiled}");
    assert!(f(&profiled, "false_positive_rate") < 0.02, "{profiled}");
    assert!(f(&profiled, "pose_mae_deg") < 0.5 * f(&without, "pose_mae_deg"), "{profiled} vs {without}");
    // Issue 12's pose target, and half the active pairs read (0.27 before the lead-in became the
    // reference pose, the profile was fitted on five seeds and the jaw line weighed less).
    assert!(f(&profiled, "pose_mae_deg") <= 1.0, "{profiled}");
    assert!(f(&profiled, "activation") > 0.45, "{profiled}");
}

#[test]
fn fit_detector_cross_validates_the_lasso_and_names_the_rules_choice() {
    let dir = scratch();
    let out_path = dir.path().join("cv.json");
    let (a, b) = (saved(101), saved(102));
    let out = yanimoji(&[
        "fit-detector",
        "--detections",
        &a,
        "--detections",
        &b,
        "--out",
        out_path.to_str().unwrap(),
        "--cross-validate",
        "10,100000",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let row = |lasso: &str| -> Vec<f64> {
        let line =
            text.lines().find(|l| l.split_whitespace().next() == Some(lasso)).expect("a row per lasso");
        line.split_whitespace().skip(1).map(|x| x.parse().unwrap()).collect()
    };
    // Columns: skill, mae_active, false_positive_rate, activation, pose.
    let (light, heavy) = (row("10"), row("100000"));
    assert!(light[3] > 0.2, "{text}");
    assert!(heavy[2] == 0.0 && heavy[3] < 0.01, "a lasso of 100000 px² reads (nearly) nothing: {text}");
    // Two fitting seeds are too few for lasso 10 (skill −0.19): the rule must not take it.
    assert!(light[0] < 0.0, "{text}");
    assert!(
        text.contains("weakest lasso with skill >= 0: ") || text.contains("no lasso given has skill >= 0")
    );
    assert!(!text.contains("weakest lasso with skill >= 0: 10\n"), "{text}");
    // The profile itself is the plain fit's.
    assert!(std::fs::read_to_string(&out_path).unwrap().contains("\"version\": 2"));

    let one = yanimoji(&[
        "fit-detector",
        "--detections",
        &a,
        "--out",
        out_path.to_str().unwrap(),
        "--cross-validate",
        "10",
    ]);
    assert_eq!(one.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&one.stderr).contains("--cross-validate needs two"));
}

#[test]
fn map_through_a_profile_warns_when_the_lead_in_taken_as_the_reference_pose_looks_turned() {
    let dir = scratch();
    let warned = |yaw: &str| -> bool {
        let frames = dir.path().join(format!("yaw{yaw}.jsonl"));
        let weights = dir.path().join(format!("yaw{yaw}-weights.jsonl"));
        let synth = yanimoji(&[
            "synth",
            "--frames",
            "45",
            "--seed",
            "3",
            "--yaw",
            yaw,
            "--out",
            frames.to_str().unwrap(),
        ]);
        assert!(synth.status.success(), "{}", String::from_utf8_lossy(&synth.stderr));
        let out = yanimoji(&[
            "map",
            "--in",
            frames.to_str().unwrap(),
            "--mapper",
            "solve",
            "--detector-profile",
            "shipped",
            "--out",
            weights.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).contains("looks turned from the camera")
    };
    assert!(warned("15"));
    assert!(!warned("0"));
}

#[test]
fn saved_detections_of_another_round_trip_are_refused_naming_the_file() {
    let out = yanimoji(&["roundtrip", "--detections", &saved(101), "--count", "200", "--seed", "7"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("seed101.jsonl") && err.contains("--seed"), "{err}");
}

#[test]
fn saved_detections_are_replayed_only_with_the_box_jitter_they_were_made_with() {
    let spec = ["--count", "200", "--seed", "101", "--max-yaw", "25", "--max-pitch", "25"];
    let file = saved(101);
    let mut args = vec!["roundtrip", "--detections", file.as_str()];
    args.extend(spec);
    args.extend(["--box-jitter", "0"]);
    let out = yanimoji(&args);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("seed101.jsonl: saved with --box-jitter 1; this run asks for 0"), "{err}");
    // fit-detector refuses files made with different jitters.
    let text = std::fs::read_to_string(saved(102)).unwrap();
    let dir = scratch();
    let other = dir.path().join("jitter0.jsonl");
    std::fs::write(&other, text.replacen("\"box_jitter\":1", "\"box_jitter\":0", 1)).unwrap();
    let profile = dir.path().join("mixed-profile.json");
    let out = yanimoji(&[
        "fit-detector",
        "--detections",
        &saved(101),
        "--detections",
        other.to_str().unwrap(),
        "--out",
        profile.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("jitter0.jsonl")
            && err.contains("detections made with --box-jitter 0, the files before it with 1"),
        "{err}"
    );
    assert!(!profile.exists());
    std::fs::write(&other, text.replacen("\"box_jitter\":1", "\"box_jitter\":9", 1)).unwrap();
    let out = yanimoji(&[
        "fit-detector",
        "--detections",
        other.to_str().unwrap(),
        "--out",
        profile.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("box_jitter 9; at most 4"));
}

#[test]
fn map_with_the_shipped_profile_saves_a_calibration_that_only_a_profiled_run_accepts() {
    let dir = scratch();
    let (seq, weights, calibration) =
        (dir.path().join("seq.jsonl"), dir.path().join("w.jsonl"), dir.path().join("cal.json"));
    let out = yanimoji(&["synth", "--frames", "45", "--seed", "3", "--out", seq.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let map = |extra: &[&str]| {
        let mut args = vec![
            "map",
            "--in",
            seq.to_str().unwrap(),
            "--out",
            weights.to_str().unwrap(),
            "--mapper",
            "solve",
        ];
        args.extend_from_slice(extra);
        yanimoji(&args)
    };
    let out = map(&["--detector-profile", "shipped", "--save-calibration", calibration.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let saved = std::fs::read_to_string(&calibration).unwrap();
    assert!(saved.contains("detector-profile-fnv1a64:"), "{saved}");
    let out = map(&["--calibration", calibration.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cal.json") && err.contains("--detector-profile"), "{err}");
    let out = map(&["--detector-profile", "shipped", "--calibration", calibration.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = yanimoji(&[
        "map",
        "--in",
        seq.to_str().unwrap(),
        "--out",
        weights.to_str().unwrap(),
        "--detector-profile",
        "shipped",
    ]);
    assert_eq!(out.status.code(), Some(2), "the seed mapper has no use for a detector profile");
}

#[test]
fn the_seed_profile_fits_on_saved_detections_and_the_round_trip_replays_with_it() {
    let dir = scratch();
    let profile = dir.path().join("seed-profile.json");
    let out = yanimoji(&[
        "fit",
        "--detections",
        &saved(101),
        "--detections",
        &saved(102),
        "--out",
        profile.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("detected samples") && text.contains("20 zero-control lead-ins"), "{text}");
    let fitted = std::fs::read_to_string(&profile).unwrap();
    let unfitted = dir.path().join("unfitted.json");
    assert!(yanimoji(&["fit", "--unfitted", "--out", unfitted.to_str().unwrap()]).status.success());
    assert_ne!(fitted, std::fs::read_to_string(&unfitted).unwrap(), "the fit moved no parameter");
    let out = yanimoji(&[
        "roundtrip",
        "--mapper",
        "seed",
        "--profile",
        profile.to_str().unwrap(),
        "--detections",
        &saved(104),
        "--count",
        "500",
        "--seed",
        "104",
        "--max-yaw",
        "25",
        "--max-pitch",
        "25",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("S+M: mae_zero"));
}
