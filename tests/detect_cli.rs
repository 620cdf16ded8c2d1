//! `yanimoji detect` end to end: an image or a folder becomes `synth`-layout JSON Lines that `map`
//! reads unchanged; frames without a face are tracked or skipped and counted; bad input exits 2
//! naming the file, and writes nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn yanimoji(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).output().unwrap()
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/detect").join(name)
}

/// A scratch folder, removed with everything in it when the guard is dropped.
fn temp_dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("yanimoji-detect-{name}-{}-", std::process::id()))
        .tempdir()
        .unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn one_image_gives_a_synth_layout_line_pts_and_a_plot() {
    let dir = temp_dir("one");
    let (out, plot) = (dir.path().join("face.jsonl"), dir.path().join("overlay.png"));
    let image = fixture("render_03_anger.png");
    let run = yanimoji(&[
        "detect",
        image.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let frames = lines(&out);
    assert_eq!(frames.len(), 1);
    let f = &frames[0];
    assert_eq!((f["frame"].as_u64(), f["t"].as_f64()), (Some(0), Some(0.0)));
    assert_eq!(f["landmarks"].as_array().unwrap().len(), 68);
    assert_eq!(f["box"].as_array().unwrap().len(), 4);
    assert!(f["score"].as_f64().unwrap() > 0.5);
    assert_eq!(f["box_source"], "detector");
    assert_eq!((f["image"]["width"].as_u64(), f["image"]["height"].as_u64()), (Some(640), Some(480)));
    assert!(f["image"]["path"].as_str().unwrap().ends_with("render_03_anger.png"));
    let overlay = image::open(&plot).unwrap();
    assert_eq!((overlay.width(), overlay.height()), (640, 480));

    let pts = dir.path().join("face.pts");
    let run =
        yanimoji(&["detect", image.to_str().unwrap(), "--format", "pts", "--out", pts.to_str().unwrap()]);
    assert!(run.status.success(), "{}", stderr(&run));
    let back = yanimoji::landmarks::read_file(&pts).unwrap();
    let x0 = f["landmarks"][0][0].as_f64().unwrap() as f32;
    assert!((back.point(0).x - x0).abs() < 1e-3);

    // With --box-jitter 0 the points are dlib's own, which the default's mean stays near.
    let own = dir.path().join("own.jsonl");
    let run =
        yanimoji(&["detect", image.to_str().unwrap(), "--box-jitter", "0", "--out", own.to_str().unwrap()]);
    assert!(run.status.success(), "{}", stderr(&run));
    let o = &lines(&own)[0];
    assert_eq!(o["box"], f["box"]);
    let face = image::open(&image).unwrap().to_rgb8();
    let model = yanimoji::detect::locate_model(None).unwrap();
    let plain = yanimoji::LandmarkDetector::new(yanimoji::detect::load_predictor(&model).unwrap(), 1);
    let found = plain.detect(&face).unwrap();
    let distance = |a: &serde_json::Value, i: usize, p: glam::Vec2| {
        (glam::Vec2::new(a[i][0].as_f64().unwrap() as f32, a[i][1].as_f64().unwrap() as f32) - p).length()
    };
    let (mut same, mut near) = (0.0f32, 0.0f32);
    for i in 0..68 {
        same = same.max(distance(&o["landmarks"], i, found.landmarks.point(i)));
        near += distance(&f["landmarks"], i, found.landmarks.point(i)) / 68.0;
    }
    assert!(same < 1e-3, "--box-jitter 0 is {same} px from dlib's prediction");
    assert!((0.05..3.0).contains(&near), "the jittered mean is {near} px from dlib's points");

    // A given box skips detection and is echoed.
    let boxed = dir.path().join("boxed.jsonl");
    let run = yanimoji(&[
        "detect",
        image.to_str().unwrap(),
        "--box",
        "165,108,423,366",
        "--out",
        boxed.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let g = &lines(&boxed)[0];
    assert_eq!(g["box"], serde_json::json!([165, 108, 423, 366]));
    assert_eq!((g["box_source"].as_str(), g["score"].is_null()), (Some("given"), true));
}

#[test]
fn a_folder_is_a_sequence_that_map_reads_unchanged() {
    let dir = temp_dir("folder");
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    // A 1.2 s neutral lead-in at 30 fps, then a smile, then a frame with no face.
    for i in 0..36 {
        std::fs::copy(fixture("render_00_neutral.png"), frames.join(format!("f{i:03}.png"))).unwrap();
    }
    std::fs::copy(fixture("render_01_smile.png"), frames.join("f036.png")).unwrap();
    image::RgbImage::from_pixel(640, 480, image::Rgb([90, 90, 100])).save(frames.join("f037.png")).unwrap();
    std::fs::write(frames.join("notes.txt"), "not an image").unwrap();

    let out = dir.path().join("detected.jsonl");
    let run = yanimoji(&["detect", frames.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert!(
        stderr(&run).contains("no face found in 1 of 38 frames: 1 predicted in a box around"),
        "{}",
        stderr(&run)
    );
    let detected = lines(&out);
    assert_eq!(detected.len(), 38);
    assert_eq!(detected[37]["box_source"], "tracked");
    assert!((detected[30]["t"].as_f64().unwrap() - 1.0).abs() < 1e-9);

    let untracked = dir.path().join("untracked.jsonl");
    let run =
        yanimoji(&["detect", frames.to_str().unwrap(), "--no-track", "--out", untracked.to_str().unwrap()]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert!(stderr(&run).contains("f037.png: no face found; the frame is skipped"), "{}", stderr(&run));
    assert_eq!(lines(&untracked).len(), 37);

    let weights = dir.path().join("weights.jsonl");
    let run = yanimoji(&[
        "map",
        "--in",
        untracked.to_str().unwrap(),
        "--mapper",
        "solve",
        "--out",
        weights.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert_eq!(std::fs::read_to_string(&weights).unwrap().lines().count(), 37);
}

#[test]
fn bad_input_exits_2_naming_the_file_and_writes_nothing() {
    let dir = temp_dir("bad");
    let out = dir.path().join("out.jsonl");
    let o = out.to_str().unwrap();
    let fails = |args: &[&str], wanted: &str| {
        let run = yanimoji(args);
        assert_eq!(run.status.code(), Some(2), "{args:?}: {}", stderr(&run));
        assert!(stderr(&run).contains(wanted), "{args:?}: wanted {wanted:?} in {}", stderr(&run));
        assert!(!out.exists(), "{args:?} left an output file");
    };
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    fails(&["detect", empty.to_str().unwrap(), "--out", o], "holds no PNG or JPEG image");
    let broken = dir.path().join("broken.png");
    std::fs::write(&broken, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    fails(&["detect", broken.to_str().unwrap(), "--out", o], "broken.png: cannot read the image");
    let blank = dir.path().join("blank.png");
    image::RgbImage::from_pixel(320, 240, image::Rgb([200, 200, 200])).save(&blank).unwrap();
    fails(&["detect", blank.to_str().unwrap(), "--out", o], "blank.png: no face found");
    fails(
        &["detect", dir.path().join("nothing.png").to_str().unwrap(), "--out", o],
        "nothing.png: no such file",
    );
    let image = fixture("render_00_neutral.png");
    let image = image.to_str().unwrap();
    fails(&["detect", image, "--model", "/nonexistent/sp68.dat", "--out", o], "libdlib-data");
    fails(
        &["detect", image, "--model", broken.to_str().unwrap(), "--out", o],
        "not a usable dlib shape predictor",
    );
    fails(&["detect", image, "--box", "10,10,5,5", "--out", o], "--box");
    fails(&["detect", image, "--fps", "0", "--out", o], "--fps");
    fails(&["detect", image, "--box-jitter", "5", "--out", o], "--box-jitter 5: at most 4");
}
