//! What an installed command needs: shell completions and man pages for every subcommand.

use std::process::Command;

fn yanimoji(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).output().unwrap()
}

#[test]
fn completions_cover_every_shell_and_subcommand() {
    for (shell, marker) in
        [("bash", "_yanimoji()"), ("zsh", "#compdef yanimoji"), ("fish", "complete -c yanimoji")]
    {
        let out = yanimoji(&["completions", shell]);
        assert!(out.status.success(), "{shell}: {}", String::from_utf8_lossy(&out.stderr));
        let script = String::from_utf8(out.stdout).unwrap();
        assert!(script.contains(marker), "{shell} script lacks {marker:?}");
        for sub in ["detect", "render", "roundtrip", "synth", "map"] {
            assert!(script.contains(sub), "{shell} script lacks {sub}");
        }
    }
    assert_eq!(yanimoji(&["completions", "tcsh"]).status.code(), Some(2));
}

#[test]
fn manpage_writes_one_page_per_command() {
    let dir =
        tempfile::Builder::new().prefix(&format!("yanimoji-man-{}-", std::process::id())).tempdir().unwrap();
    let out = yanimoji(&["manpage", "--out", dir.path().to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for page in ["yanimoji.1", "yanimoji-detect.1", "yanimoji-render.1", "yanimoji-roundtrip.1"] {
        let text = std::fs::read_to_string(dir.path().join(page)).unwrap();
        assert!(text.starts_with(".ie") || text.contains(".TH"), "{page} is not a man page");
    }
    let detect = std::fs::read_to_string(dir.path().join("yanimoji-detect.1")).unwrap();
    assert!(detect.contains("upsample"), "the detect page documents its flags");
    let missing = dir.path().join("missing");
    assert_eq!(yanimoji(&["manpage", "--out", missing.to_str().unwrap()]).status.code(), Some(2));
}
