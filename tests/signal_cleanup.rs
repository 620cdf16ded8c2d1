//! SIGTERM and SIGINT during a long write remove the atomic writer's temporary file: nothing of
//! the interrupted output is left, neither the target nor a `.NAME.RANDOM.tmp`.

use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A scratch folder, removed with everything in it when the guard is dropped.
fn scratch(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("yanimoji-signal-{tag}-{}-", std::process::id()))
        .tempdir()
        .unwrap()
}

fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.unwrap().file_name().into_string().ok())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

/// Starts a synth that streams far more frames than it can write before the signal, waits until
/// its temporary file exists, sends `signal` (a `kill` name), and checks what is left.
fn interrupt(signal: &str, number: i32) {
    let dir = scratch(signal);
    let target = dir.path().join("big.jsonl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_yanimoji"))
        .args(["synth", "--frames", "2000000", "--out"])
        .arg(&target)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while temporaries(dir.path()).is_empty() {
        assert!(start.elapsed() < Duration::from_secs(60), "no temporary file appeared");
        assert!(child.try_wait().unwrap().is_none(), "synth ended before the signal");
        std::thread::sleep(Duration::from_millis(20));
    }
    let sent = Command::new("kill").arg(format!("-{signal}")).arg(child.id().to_string()).status().unwrap();
    assert!(sent.success());
    let status = child.wait().unwrap();
    assert_eq!(status.signal(), Some(number), "dies of the signal: {status:?}");
    assert_eq!(temporaries(dir.path()), Vec::<String>::new(), "temporary file removed");
    assert!(!target.exists(), "no partial output under the target's name");
}

#[test]
fn sigterm_removes_the_temporary_file() {
    interrupt("TERM", 15);
}

#[test]
fn sigint_removes_the_temporary_file() {
    interrupt("INT", 2);
}
