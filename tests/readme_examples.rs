//! README.md's shell examples run as written: every ```` ```sh ```` block, in order, under
//! `bash -euo pipefail` in one scratch copy of the repository, with `yanimoji` on PATH being the
//! binary under test. Blocks that call cargo are recognised by name: `cargo run --release -- X`
//! runs as `yanimoji X`, and the two that cannot run here (the test suite itself, the install) are
//! skipped and counted.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

mod common;

/// The tracked files and folders the examples read, copied (not linked: `avatar build`, `golden
/// bless` and `fit --out src/...` write into them) into the scratch clone.
const FROM_THE_CLONE: &[&str] =
    &["avatars", "golden", "tests/fixtures/detect/roundtrip", "src/mapper/default_profile.json"];

/// The cargo blocks that are not run, each with the reason. Any other use of cargo in a block
/// fails the test, except `cargo run --release -- ARGS` lines, which run as `yanimoji ARGS`.
const SKIPPED: &[(&str, &str)] = &[
    ("cargo test --release", "the test suite itself, which this test is part of"),
    ("cargo install --path .", "the install: here `yanimoji` on PATH is the binary cargo test built"),
];

const CARGO_RUN: &str = "cargo run --release -- ";

/// One ```` ```sh ```` block: the README line of its first command, and its text.
struct Block {
    line: usize,
    text: String,
}

impl Block {
    fn first_line(&self) -> &str {
        self.text.lines().next().unwrap_or("")
    }
}

/// Every ```` ```sh ```` block of `readme`, in order. Other shell fence names are refused, so no
/// example escapes the test by its language tag; ```` ```text ```` blocks are not examples.
fn sh_blocks(readme: &str) -> Vec<Block> {
    let mut blocks = Vec::new();
    let mut open: Option<Block> = None;
    for (i, line) in readme.lines().enumerate() {
        let fence = line.trim_end();
        match &mut open {
            None if fence == "```sh" => open = Some(Block { line: i + 2, text: String::new() }),
            None => {
                for tag in ["```bash", "```shell", "```console", "```zsh"] {
                    assert!(!fence.starts_with(tag), "README.md line {}: use ```sh, not {tag}", i + 1);
                }
            }
            Some(_) if fence == "```" => blocks.extend(open.take()),
            Some(block) => {
                block.text.push_str(line);
                block.text.push('\n');
            }
        }
    }
    assert!(open.is_none(), "README.md: a ```sh block is never closed");
    blocks
}

/// What the test does with a block: its script, or why it is skipped.
fn script_of(block: &Block) -> Result<String, &'static str> {
    if let Some((_, why)) = SKIPPED.iter().find(|(text, _)| block.text.trim() == *text) {
        return Err(why);
    }
    let lines = block.text.lines().map(|line| match line.strip_prefix(CARGO_RUN) {
        Some(args) => format!("yanimoji {args}"),
        None => {
            assert!(
                !line.split_whitespace().any(|word| word == "cargo"),
                "README.md line {}: block `{}` calls cargo in a way this test does not know: \
                 add it to SKIPPED or write it as `{CARGO_RUN}...`",
                block.line,
                block.first_line()
            );
            line.to_owned()
        }
    });
    Ok(lines.collect::<Vec<_>>().join("\n"))
}

fn copy(from: &Path, to: &Path) {
    if from.is_dir() {
        std::fs::create_dir_all(to).unwrap();
        for entry in std::fs::read_dir(from).unwrap() {
            let entry = entry.unwrap();
            copy(&entry.path(), &to.join(entry.file_name()));
        }
    } else {
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(from, to).unwrap_or_else(|e| panic!("copying {}: {e}", from.display()));
    }
}

/// A scratch directory with `clone/` (the files the examples read) and `bin/yanimoji`.
fn scratch_clone() -> (PathBuf, PathBuf, PathBuf) {
    let root = common::temp_dir("readme");
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let clone = root.join("clone");
    for path in FROM_THE_CLONE {
        copy(&repo.join(path), &clone.join(path));
    }
    let bin = root.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_yanimoji"), bin.join("yanimoji")).unwrap();
    (root, clone, bin)
}

/// The files the block names with `--out` (literally: not `-`, no shell expansion), which a
/// successful run must have written.
fn outputs(script: &str) -> Vec<&str> {
    let words: Vec<&str> = script.split_whitespace().collect();
    let literal = |w: &str| w != "-" && !w.contains(['$', '"', '\'', '*']);
    words.windows(2).filter(|w| w[0] == "--out" && literal(w[1])).map(|w| w[1]).collect()
}

#[test]
fn every_readme_shell_example_runs_in_order_on_a_fresh_clone() {
    let started = Instant::now();
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let blocks = sh_blocks(&readme);
    assert!(blocks.len() >= 10, "README.md has {} ```sh blocks; the examples are gone", blocks.len());
    let (root, clone, bin) = scratch_clone();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let (mut ran, mut skipped) = (0, Vec::new());
    for block in &blocks {
        let script = match script_of(block) {
            Ok(script) => script,
            Err(why) => {
                eprintln!("README.md line {}: skipped `{}`: {why}", block.line, block.first_line());
                skipped.push(block.first_line().to_owned());
                continue;
            }
        };
        let start = Instant::now();
        let out = Command::new("bash")
            .args(["-euo", "pipefail", "-c", &script])
            .current_dir(&clone)
            .env("PATH", &path)
            // `golden bless` is refused under CI by design; the examples run as on a clone.
            .env_remove("CI")
            .stdin(Stdio::null())
            .output()
            .expect("bash runs");
        assert!(
            out.status.success(),
            "README.md line {}: block `{}` failed ({}); scratch clone left in {}\n--- stderr ---\n{}\n\
             --- stdout ---\n{}",
            block.line,
            block.first_line(),
            out.status,
            clone.display(),
            String::from_utf8_lossy(&out.stderr),
            String::from_utf8_lossy(&out.stdout),
        );
        for file in outputs(&script) {
            assert!(
                clone.join(file).exists(),
                "README.md line {}: block `{}` succeeded but did not write {file}",
                block.line,
                block.first_line()
            );
        }
        eprintln!("README.md line {}: {:.1} s `{}`", block.line, start.elapsed().as_secs_f64(), block.first_line());
        ran += 1;
    }
    let expected: Vec<&str> = SKIPPED.iter().map(|(text, _)| *text).collect();
    assert_eq!(skipped, expected, "exactly the listed cargo blocks are skipped, once each");
    assert_eq!(ran + skipped.len(), blocks.len());
    eprintln!("{ran} blocks ran, {} skipped, in {:.1} s", skipped.len(), started.elapsed().as_secs_f64());
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn blocks_are_found_named_and_rewritten() {
    let readme = "intro\n```sh\ncargo run --release -- sheet --out a.png\n```\n```text\nnot run\n```\n\
                  ```sh\ncargo test --release\n```\n";
    let blocks = sh_blocks(readme);
    assert_eq!(blocks.len(), 2);
    assert_eq!((blocks[0].line, blocks[0].first_line()), (3, "cargo run --release -- sheet --out a.png"));
    assert_eq!(script_of(&blocks[0]).unwrap(), "yanimoji sheet --out a.png");
    assert!(script_of(&blocks[1]).is_err());
    assert_eq!(outputs("yanimoji map --out w.jsonl\nyanimoji fit --out -\nx --out \"d/$i\""), ["w.jsonl"]);
    let odd = Block { line: 9, text: "cargo build\n".into() };
    assert!(std::panic::catch_unwind(|| script_of(&odd)).is_err(), "an unknown cargo call is refused");
}
