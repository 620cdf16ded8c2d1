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
    let (frames, mapped) = (dir.path().join("frames.jsonl"), dir.path().join("mapped.jsonl"));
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
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn read_lines(path: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

fn max_weight(line: &serde_json::Value) -> f64 {
    line["weights"].as_object().unwrap().values().map(|w| w.as_f64().unwrap()).fold(0.0, f64::max)
}

/// `line` (one `yanimoji detect` JSON line) repeated as a still one-second lead-in plus `extra`
/// frames, at 30 fps.
fn still_sequence(line: &str, frames: usize) -> String {
    let frame: serde_json::Value = serde_json::from_str(line).unwrap();
    (0..frames)
        .map(|k| {
            let mut f = frame.clone();
            f["frame"] = k.into();
            f["t"] = (k as f64 / 30.0).into();
            f.to_string() + "\n"
        })
        .collect()
}

#[test]
fn through_the_detector_the_calibrated_lead_in_maps_to_neutral() {
    // `yanimoji detect tests/fixtures/detect/render_00_neutral.png`: the bundled avatar at rest,
    // whose detected points sit several pixels off its anchors.
    let dir = common::temp_dir("solve-detected-lead-in");
    let detected = std::fs::read_to_string("tests/fixtures/detect/render_00_neutral.jsonl").unwrap();
    let (frames, mapped) = (dir.path().join("lead_in.jsonl"), dir.path().join("mapped.jsonl"));
    std::fs::write(&frames, still_sequence(detected.lines().next().unwrap(), 45)).unwrap();
    let run = yanimoji(&[
        "map",
        "--in",
        frames.to_str().unwrap(),
        "--mapper",
        "solve",
        "--out",
        mapped.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let lines = read_lines(&mapped);
    assert_eq!(lines.len(), 45);
    for line in &lines {
        assert!(max_weight(line) <= 0.05, "{line}");
    }
}

#[test]
fn a_saved_calibration_maps_single_frames_as_the_calibrating_run_did() {
    let dir = common::temp_dir("solve-saved");
    let (frames, mapped, calibration) =
        (dir.path().join("frames.jsonl"), dir.path().join("mapped.jsonl"), dir.path().join("me.json"));
    let synth = yanimoji(&[
        "synth",
        "--frames",
        "90",
        "--seed",
        "8",
        "--identity",
        "random",
        "--out",
        frames.to_str().unwrap(),
    ]);
    assert!(synth.status.success(), "{}", stderr(&synth));
    let (f, m, c) = (frames.to_str().unwrap(), mapped.to_str().unwrap(), calibration.to_str().unwrap());
    let run = yanimoji(&["map", "--in", f, "--mapper", "solve", "--out", m, "--save-calibration", c]);
    assert!(run.status.success(), "{}", stderr(&run));
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&calibration).unwrap()).unwrap();
    for key in ["format", "version", "avatar", "camera", "identity", "neutral_offsets_m"] {
        assert!(saved.get(key).is_some(), "{key} missing from {saved}");
    }
    let (truth, in_run) = (read_lines(&frames), read_lines(&mapped));
    for k in (30..90).step_by(10) {
        let single = dir.path().join(format!("frame{k}.json"));
        std::fs::write(&single, truth[k]["landmarks"].to_string()).unwrap();
        let out = dir.path().join(format!("frame{k}.out.jsonl"));
        let run = yanimoji(&[
            "map",
            "--in",
            single.to_str().unwrap(),
            "--mapper",
            "solve",
            "--calibration",
            c,
            "--image-size",
            "640x480",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(run.status.success(), "{}", stderr(&run));
        let alone = &read_lines(&out)[0];
        for (name, w) in in_run[k]["weights"].as_object().unwrap() {
            let (a, b) = (w.as_f64().unwrap(), alone["weights"][name].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-4, "frame {k} {name}: {a} in the run, {b} alone");
        }
        for axis in ["yaw", "pitch", "roll"] {
            let (a, b) = (in_run[k]["pose"][axis].as_f64().unwrap(), alone["pose"][axis].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-4, "frame {k} {axis}: {a}° in the run, {b}° alone");
        }
    }
    // The file is refused, naming it, by the other mapper and for another avatar or version.
    let other = dir.path().join("other.json");
    let text = std::fs::read_to_string(&calibration).unwrap();
    let fingerprint = saved["avatar"].as_str().unwrap();
    let out = dir.path().join("refused.jsonl");
    let cases = [
        (text.clone(), "seed", "a solver calibration (saved by --mapper solve)"),
        (text.replace(fingerprint, "fnv1a64:0000000000000000"), "solve", "made for another avatar"),
        (text.replace("\"version\": 1", "\"version\": 7"), "solve", "version 7"),
    ];
    for (content, mapper, wanted) in cases {
        std::fs::write(&other, content).unwrap();
        let run = yanimoji(&[
            "map",
            "--in",
            f,
            "--mapper",
            mapper,
            "--calibration",
            other.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(run.status.code(), Some(2), "{}", stderr(&run));
        let message = stderr(&run);
        assert!(message.contains(other.to_str().unwrap()) && message.contains(wanted), "{message}");
        assert!(!out.exists());
    }
}

#[test]
fn any_camera_a_1920x1080_detection_with_a_1400_px_focal_length_maps_to_its_pose() {
    use glam::{Affine3A, Vec2, Vec3};
    use yanimoji::camera::Camera;
    use yanimoji::face::{FaceParams, Generator, Identity};
    use yanimoji::pose::HeadPose;

    let avatar = yanimoji::avatar::load(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH)).unwrap();
    let generator = Generator::from_avatar(&avatar).unwrap();
    // Straight in front of the face, 0.9 m away.
    let eye = generator.camera().position() * Vec3::new(1.0, 1.0, 0.0) + Vec3::new(0.0, 0.0, 0.9);
    let camera =
        Camera::from_intrinsics(1400.0, Vec2::new(960.0, 540.0), 1920, 1080, Affine3A::from_translation(eye));
    let identity = Identity::random(12, 0);
    let pose_of =
        |k: usize| if k < 30 { HeadPose::default() } else { HeadPose::from_degrees(20.0, -12.0, 5.0) };
    let lines: String = (0..40)
        .map(|k| {
            let params = FaceParams {
                identity,
                pose: pose_of(k),
                camera: Some(camera),
                sample: k as u64,
                ..FaceParams::default()
            };
            let landmarks = generator.generate(&params).unwrap().landmarks;
            let points: Vec<[f32; 2]> = landmarks.points().iter().map(|p| [p.x, p.y]).collect();
            let line = serde_json::json!({
                "frame": k, "t": k as f64 / 30.0, "landmarks": points,
                "image": {"path": format!("f{k:03}.png"), "width": 1920, "height": 1080},
            });
            line.to_string() + "\n"
        })
        .collect();
    let dir = common::temp_dir("solve-camera");
    let (frames, mapped) = (dir.path().join("hd.jsonl"), dir.path().join("mapped.jsonl"));
    std::fs::write(&frames, &lines).unwrap();
    let (f, m) = (frames.to_str().unwrap(), mapped.to_str().unwrap());
    let error = |args: &[&str]| {
        let run = yanimoji(&[&["map", "--in", f, "--mapper", "solve", "--out", m][..], args].concat());
        let got = read_lines(&mapped)[35]["pose"].clone();
        assert!(run.status.success(), "{}", stderr(&run));
        ["yaw", "pitch", "roll"]
            .iter()
            .zip([20.0, -12.0, 5.0])
            .map(|(a, t)| (got[a].as_f64().unwrap() - t).abs())
            .fold(0.0, f64::max)
    };
    let right = error(&["--focal-px", "1400"]);
    assert!(right < 0.05, "{right}° off with the right focal length");
    // The default focal length is the image width (1920 px): the pose is then off.
    assert!(error(&[]) > 5.0 * right);
    // The flags must agree with the file.
    let run = yanimoji(&["map", "--in", f, "--mapper", "solve", "--out", m, "--image-size", "640x480"]);
    assert_eq!(run.status.code(), Some(2));
    assert!(
        stderr(&run).contains("--image-size 640x480, but the input's frames are 1920x1080"),
        "{}",
        stderr(&run)
    );
}

#[test]
fn a_detection_of_frames_of_differing_image_sizes_is_an_error() {
    let dir = common::temp_dir("solve-mixed");
    let detected = std::fs::read_to_string("tests/fixtures/detect/render_00_neutral.jsonl").unwrap();
    let mut lines: Vec<String> =
        still_sequence(detected.lines().next().unwrap(), 40).lines().map(str::to_owned).collect();
    lines[35] = lines[35].replace("\"width\":640", "\"width\":1280");
    let (frames, mapped) = (dir.path().join("mixed.jsonl"), dir.path().join("mapped.jsonl"));
    std::fs::write(&frames, lines.join("\n") + "\n").unwrap();
    for mapper in ["solve", "seed"] {
        let run = yanimoji(&[
            "map",
            "--in",
            frames.to_str().unwrap(),
            "--mapper",
            mapper,
            "--out",
            mapped.to_str().unwrap(),
        ]);
        assert_eq!(run.status.code(), Some(2), "{}", stderr(&run));
        let wanted = format!(
            "{}:36: this frame's image is 1280x480, the first frame's (line 1) is 640x480",
            frames.display()
        );
        assert!(stderr(&run).contains(&wanted), "{}", stderr(&run));
        assert!(!mapped.exists());
    }
}
