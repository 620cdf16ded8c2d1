//! The binary under hostile input: special files, numbers beyond f32, outputs on inputs or on
//! each other, half-written output sets and a manifest that tries to defeat the golden gate.
//! Each must exit 2 with a message naming the file, never panic, hang or write anything.

mod common;

use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::temp_dir;

/// Runs the binary with `args`, killing it after 60 s (a FIFO read would hang forever);
/// returns (exit code, stderr).
fn run(args: &[&str]) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_yanimoji"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut stderr = String::new();
            std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
            return (status.code().unwrap_or(-1), stderr);
        }
        if started.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("yanimoji {args:?} hung");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn fails(args: &[&str], expect: &[&str]) -> String {
    let (code, stderr) = run(args);
    assert_eq!(code, 2, "yanimoji {args:?}: exit {code}, expected 2; stderr: {stderr}");
    for needle in expect {
        assert!(stderr.contains(needle), "yanimoji {args:?}: expected {needle:?} in: {stderr}");
    }
    stderr
}

fn mkfifo(path: &Path) {
    assert!(Command::new("mkfifo").arg(path).status().unwrap().success());
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

#[test]
fn special_files_are_never_replaced() {
    let dir = temp_dir("hostile-special-out");
    let fifo = dir.path().join("out.jsonl");
    mkfifo(&fifo);
    fails(&["synth", "--out", s(&fifo)], &["out.jsonl", "FIFO"]);
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    if Path::new("/dev/full").exists() {
        fails(&["synth", "--out", "/dev/full"], &["/dev/full", "character device"]);
        assert!(std::fs::metadata("/dev/full").unwrap().file_type().is_char_device());
    }
    assert_eq!(files_in(dir.path()), vec![fifo], "no temporary file left");
}

#[test]
fn special_input_files_are_refused_without_blocking() {
    let dir = temp_dir("hostile-special-in");
    let fifo = dir.path().join("in.jsonl");
    mkfifo(&fifo);
    let out = dir.path().join("out.jsonl");
    fails(&["map", "--in", s(&fifo), "--out", s(&out)], &["in.jsonl", "FIFO"]);
    fails(
        &["render", "--weights-file", s(&fifo), "--out", s(&dir.path().join("r.png"))],
        &["in.jsonl", "FIFO"],
    );
    fails(&["render", "--weights-file", "/dev/zero", "--out", s(&dir.path().join("r.png"))], &["/dev/zero"]);
    fails(&["synth", "--avatar", s(&fifo), "--out", s(&out)], &["in.jsonl", "not a regular file"]);
    assert!(!out.exists());
}

#[test]
fn numbers_beyond_f32_are_errors_not_panics() {
    let dir = temp_dir("hostile-f32");
    let weights = dir.path().join("w.json");
    std::fs::write(&weights, r#"{"JawOpen": 1e39}"#).unwrap();
    fails(
        &["render", "--weights-file", s(&weights), "--out", s(&dir.path().join("r.png"))],
        &["w.json", "JawOpen"],
    );
    let points: Vec<[f64; 2]> =
        (0..68).map(|i| [100.0 + f64::from(i), if i == 7 { 1e39 } else { 200.0 }]).collect();
    let face = dir.path().join("face.json");
    std::fs::write(&face, serde_json::to_string(&points).unwrap()).unwrap();
    let calibration = dir.path().join("c.json");
    fails(
        &["map", "--in", s(&face), "--out", s(&dir.path().join("o.jsonl")), "--calibration", s(&calibration)],
        &["face.json", "[7]", "finite"],
    );
    assert_eq!(files_in(dir.path()), vec![dir.path().join("face.json"), weights]);
}

#[test]
fn a_json_object_that_names_a_key_twice_is_an_error_not_its_last_value() {
    let dir = temp_dir("hostile-duplicate-keys");
    let weights = dir.path().join("w.json");
    std::fs::write(&weights, r#"{"JawOpen": 0.2, "JawOpen": 0.9}"#).unwrap();
    fails(
        &["render", "--weights-file", s(&weights), "--out", s(&dir.path().join("r.png"))],
        &["w.json", "`JawOpen` appears twice"],
    );
    let sequence = dir.path().join("seq.jsonl");
    std::fs::write(&sequence, "{\"t\": 0, \"weights\": {\"JawOpen\": 0.2, \"JawOpen\": 0.9}}\n").unwrap();
    fails(
        &["animate", "--in", s(&sequence), "--out", s(&dir.path().join("take.glb"))],
        &["seq.jsonl:1", "appears twice"],
    );
    let points: Vec<[f64; 2]> = (0..68).map(|i| [100.0 + f64::from(i), 200.0]).collect();
    let line =
        format!("{{\"t\": 0, \"t\": 1, \"landmarks\": {}}}\n", serde_json::to_string(&points).unwrap());
    let frames = dir.path().join("frames.jsonl");
    std::fs::write(&frames, line).unwrap();
    fails(
        &["map", "--in", s(&frames), "--out", s(&dir.path().join("o.jsonl"))],
        &["frames.jsonl", "`t` appears twice"],
    );
    assert_eq!(files_in(dir.path()), vec![dir.path().join("frames.jsonl"), sequence, weights]);
}

#[test]
fn an_output_on_an_input_or_on_another_output_is_refused() {
    let dir = temp_dir("hostile-overlap");
    let input = dir.path().join("x.jsonl");
    std::fs::write(&input, "precious\n").unwrap();
    fails(&["map", "--in", s(&input), "--out", s(&input)], &["--in", "--out", "same file"]);
    let spelled = format!("{}/./x.jsonl", dir.path().display());
    fails(&["map", "--in", s(&input), "--out", &spelled], &["same file"]);
    let avatar = dir.path().join("a.glb");
    std::fs::write(&avatar, "not really an avatar").unwrap();
    fails(&["fit", "--avatar", s(&avatar), "--out", s(&avatar), "--unfitted"], &["--avatar", "--out"]);
    let png = dir.path().join("p.png");
    fails(&["synth", "--out", s(&png), "--plot", s(&png)], &["--out", "--plot"]);
    let f = dir.path().join("f");
    fails(&["roundtrip", "--count", "1", "--json", s(&f), "--csv", s(&f)], &["--json", "--csv"]);
    assert_eq!(std::fs::read_to_string(&input).unwrap(), "precious\n");
    assert_eq!(std::fs::read_to_string(&avatar).unwrap(), "not really an avatar");
    assert_eq!(files_in(dir.path()), vec![avatar, input]);
}

#[test]
fn a_command_writes_all_its_outputs_or_none() {
    let dir = temp_dir("hostile-partial");
    let json = dir.path().join("r.json");
    fails(
        &["roundtrip", "--count", "1", "--json", s(&json), "--csv", "/nonexistent/x.csv"],
        &["--csv", "/nonexistent"],
    );
    let frames = dir.path().join("frames.jsonl");
    let (code, stderr) = run(&["synth", "--frames", "40", "--out", s(&frames)]);
    assert_eq!(code, 0, "{stderr}");
    let weights = dir.path().join("w.jsonl");
    fails(
        &["map", "--in", s(&frames), "--out", s(&weights), "--save-calibration", "/nonexistent/c.json"],
        &["--save-calibration", "/nonexistent"],
    );
    // A calibration that cannot be made (one frame) must not leave the weights behind either.
    let one = dir.path().join("one.pts");
    let (code, stderr) = run(&["synth", "--format", "pts", "--out", s(&one)]);
    assert_eq!(code, 0, "{stderr}");
    let calibration = dir.path().join("c.json");
    fails(
        &[
            "map",
            "--mapper",
            "solve",
            "--in",
            s(&one),
            "--out",
            s(&weights),
            "--save-calibration",
            s(&calibration),
        ],
        &["--save-calibration", "no calibration was made"],
    );
    assert_eq!(files_in(dir.path()), vec![frames, one]);
    // `-` is standard output for text (tests/stdout_outputs.rs); a binary output refuses it.
    fails(
        &["synth", "--out", s(&dir.path().join("x.jsonl")), "--plot", "-"],
        &["--plot -", "binary", "standard output"],
    );
}

#[test]
fn the_manifest_cannot_defeat_the_golden_gate() {
    let dir = temp_dir("hostile-manifest");
    let golden = dir.path().join("golden");
    std::fs::create_dir_all(&golden).unwrap();
    let manifest = golden.join("manifest.toml");
    let refused = |case: &str, expect: &str| {
        std::fs::write(&manifest, format!("[[case]]\n{case}\n")).unwrap();
        fails(
            &["golden", "check", "--manifest", s(&manifest), "--out-dir", s(&dir.path().join("out"))],
            &["manifest.toml", expect],
        );
    };
    refused(
        "name = \"a\"\ntolerance = { max_failing_fraction = nan, reason = \"x\" }",
        "max_failing_fraction",
    );
    refused("name = \"a\"\ntolerance = { hard_cap = 40.0, reason = \"\" }", "reason");
    refused("name = \"a\"\nspp = 0", "spp");
    refused("name = \"a\"\nweights = \"JawOpen=NaN\"", "JawOpen=NaN");
    refused("name = \"a\"\nyaw = nan", "yaw");
    refused("name = \"a\"\nsize = [100000, 100000]", "size");
    refused("name = \"\"", "empty name");
    assert_eq!(files_in(&golden), vec![manifest.clone()], "nothing rendered into golden/");
}

#[test]
fn sizes_and_counts_that_would_exhaust_memory_exit_2() {
    let dir = temp_dir("hostile-memory");
    let out = dir.path().join("o.jsonl");
    fails(&["synth", "--frames", "2", "--fps", "1e-9", "--out", s(&out)], &["24 h"]);
    fails(&["synth", "--frames", "20000000", "--out", s(&out)], &["frames"]);
    fails(
        &["render", "--size", "8192x8192", "--out", s(&dir.path().join("r.png"))],
        &["--size", "too large"],
    );
    fails(&["sheet", "--tile", "8000x8000", "--out", s(&dir.path().join("s.png"))], &["--tile", "too large"]);
    fails(&["sheet", "--tile", "1024x1024", "--out", s(&dir.path().join("s.png"))], &["51 tiles"]);
    fails(
        &["fit", "--samples", "18446744073709551615", "--out", s(&dir.path().join("p.json"))],
        &["--samples"],
    );
    fails(&["roundtrip", "--count", "4000000000"], &["--count"]);
    fails(&["roundtrip", "--count", "1", "--ridge-px2", "NaN"], &["--ridge-px2"]);
    fails(&["roundtrip", "--count", "1", "--lasso-px2", "inf"], &["--lasso-px2"]);
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn a_streamed_sequence_is_the_same_with_or_without_a_plot() {
    let dir = temp_dir("hostile-stream");
    let (long, short) = (dir.path().join("long.jsonl"), dir.path().join("short.jsonl"));
    let (code, stderr) = run(&["synth", "--frames", "90", "--out", s(&long)]);
    assert_eq!(code, 0, "{stderr}");
    let (code, stderr) =
        run(&["synth", "--frames", "90", "--out", s(&short), "--plot", s(&dir.path().join("p.png"))]);
    assert_eq!(code, 0, "{stderr}");
    let (a, b) = (std::fs::read_to_string(&long).unwrap(), std::fs::read_to_string(&short).unwrap());
    assert_eq!(a, b, "streamed output is deterministic");
    assert_eq!(a.lines().count(), 90);
    assert!(dir.path().join("p.png").exists());
}

#[test]
fn render_takes_only_what_synth_takes() {
    let dir = temp_dir("hostile-render-values");
    let png = dir.path().join("r.png");
    fails(
        &["render", "--weights", "JawOpen=2", "--out", s(&png)],
        &["--weights", "JawOpen", "outside [0, 1]"],
    );
    fails(&["render", "--weights", "0=-1", "--out", s(&png)], &["target 0", "outside"]);
    fails(&["render", "--yaw", "NaN", "--out", s(&png)], &["--yaw"]);
    fails(&["render", "--roll", "inf", "--out", s(&png)], &["--roll"]);
    fails(&["render", "--pitch", "1e39", "--out", s(&png)], &["--pitch"]);
    let sequence = dir.path().join("seq.jsonl");
    std::fs::write(&sequence, "{\"weights\": {\"JawOpen\": 5}}\n").unwrap();
    fails(&["render", "--sequence", s(&sequence), "--out", s(dir.path())], &["seq.jsonl:1", "outside"]);
    assert_eq!(files_in(dir.path()), vec![sequence]);
}

#[test]
fn an_os_error_is_printed_once() {
    let dir = temp_dir("hostile-twice");
    let stderr = fails(&["synth", "--out", s(dir.path())], &["is a directory"]);
    assert_eq!(stderr.matches("is a directory").count(), 1, "{stderr}");
    let stderr = fails(
        &["map", "--in", s(&dir.path().join("nope.jsonl")), "--out", s(&dir.path().join("o.jsonl"))],
        &["nope.jsonl"],
    );
    assert_eq!(stderr.matches("No such file").count(), 1, "{stderr}");
}

/// Runs the binary under a 1 GiB address-space limit (`ulimit -v` in a shell, so no unsafe
/// `setrlimit` here); returns (exit code, stderr).
fn run_limited(args: &[&str]) -> (i32, String) {
    let out = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 1048576 && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_yanimoji"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .output()
        .unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn memory_bounds_hold_under_a_1_gib_address_space() {
    let dir = temp_dir("hostile-rlimit");
    let (code, stderr) = run_limited(&["synth", "--frames", "5", "--out", s(&dir.path().join("ok.jsonl"))]);
    assert_eq!(code, 0, "an ordinary run fits in 1 GiB: {stderr}");
    for args in [
        vec!["synth", "--frames", "2", "--fps", "1e-9", "--out", "-"],
        vec!["roundtrip", "--count", "4000000000"],
        vec!["fit", "--samples", "18446744073709551615", "--out", "p.json"],
        vec!["render", "--size", "8192x8192", "--out", "r.png"],
        vec!["sheet", "--tile", "4000x4000", "--out", "s.png"],
    ] {
        let (code, stderr) = run_limited(&args);
        assert_eq!(code, 2, "{args:?} under 1 GiB: exit {code}: {stderr}");
        assert!(stderr.starts_with("error: "), "{args:?}: {stderr}");
    }
}
