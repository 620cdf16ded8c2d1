//! `render --sequence --skip-existing`: a sequence render killed part-way (SIGKILL) and resumed
//! ends with frames byte-identical to an uninterrupted run, re-renders a frame that does not
//! decode, and leaves no temporary file behind.

mod cli_support;

use cli_support::{ok, temp_dir};

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const FRAMES: usize = 12;

fn render(seq: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_yanimoji"));
    command
        .args([
            "render",
            "--sequence",
            seq.to_str().unwrap(),
            "--size",
            "160x120",
            "--spp",
            "4",
            "--threads",
            "1",
        ])
        .arg("--out")
        .arg(out)
        .args(extra);
    command
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_killed_render_resumes_to_the_same_frames_and_leaves_no_partial_file() {
    let dir = temp_dir("kill");
    let seq = dir.path().join("seq.jsonl");
    let lines: Vec<String> = (0..FRAMES)
        .map(|i| {
            format!(
                "{{\"t\":{},\"weights\":{{\"JawOpen\":{}}},\"pose\":{{\"yaw\":{},\"pitch\":0,\"roll\":0}}}}",
                i as f64 * 0.1,
                i as f64 / FRAMES as f64,
                i * 3
            )
        })
        .collect();
    std::fs::write(&seq, lines.join("\n") + "\n").unwrap();
    let (reference, resumed) = (dir.path().join("reference"), dir.path().join("resumed"));
    std::fs::create_dir_all(&reference).unwrap();
    std::fs::create_dir_all(&resumed).unwrap();
    ok(&render(&seq, &reference, &[]).output().unwrap());
    assert_eq!(names(&reference).len(), FRAMES);

    let mut child = render(&seq, &resumed, &[]).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let start = Instant::now();
    while !resumed.join("frame_00002.png").exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "no third frame in two minutes");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = names(&resumed).iter().filter(|n| n.starts_with("frame_")).count();
    assert!(done < FRAMES, "killed part-way ({done} of {FRAMES} frames written)");
    // What a kill can leave besides: a frame that does not decode, a temporary file.
    std::fs::write(resumed.join("frame_00001.png"), b"\x89PNG\r\n\x1a\n truncated").unwrap();
    std::fs::write(resumed.join(".frame_00007.png.4242.tmp"), b"half a frame").unwrap();

    let out = render(&seq, &resumed, &["--skip-existing"]).output().unwrap();
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("skipped") && err.contains("existing frame"), "{err}");
    assert!(err.contains("removed 1 temporary file"), "{err}");
    assert_eq!(names(&resumed), names(&reference), "all frames, nothing else");
    for name in names(&reference) {
        assert_eq!(
            std::fs::read(reference.join(&name)).unwrap(),
            std::fs::read(resumed.join(&name)).unwrap(),
            "{name}"
        );
    }
    // Another shard's temporary file is not this shard's to delete: it may still be running.
    let other = resumed.join(".frame_00004.png.4242.tmp");
    std::fs::write(&other, b"x").unwrap();
    ok(&render(&seq, &resumed, &["--skip-existing", "--shard", "0/3"]).output().unwrap());
    assert!(other.exists(), "frame 4 is shard 1's (4 mod 3), not shard 0's");
    ok(&render(&seq, &resumed, &["--skip-existing", "--shard", "1/3"]).output().unwrap());
    assert!(!other.exists(), "shard 1 cleans its own");
}
