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

/// What the test does with a block.
#[derive(Debug, PartialEq)]
enum Plan {
    /// Run this script (the block, `cargo run --release --` lines as `yanimoji`).
    Run(String),
    /// A listed cargo block, with the reason it cannot run here.
    Skip(&'static str),
    /// A cargo call this test does not know: the test fails rather than guess.
    Unknown(String),
}

fn plan(block: &Block) -> Plan {
    if let Some((_, why)) = SKIPPED.iter().find(|(text, _)| block.text.trim() == *text) {
        return Plan::Skip(why);
    }
    let mut script = Vec::new();
    for line in block.text.lines() {
        match line.strip_prefix(CARGO_RUN) {
            Some(args) => script.push(format!("yanimoji {args}")),
            None if line.split_whitespace().any(|word| word == "cargo") => {
                return Plan::Unknown(line.to_owned())
            }
            None => script.push(line.to_owned()),
        }
    }
    Plan::Run(script.join("\n"))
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

/// A scratch directory with `clone/` (holding copies of `files` from the repository) and
/// `bin/yanimoji`: its guard (the directory is removed when it is dropped), `clone` and `bin`.
fn scratch_clone_of(files: &[&str]) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let root = common::temp_dir(&format!("readme-{}", files.len()));
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let clone = root.path().join("clone");
    std::fs::create_dir_all(&clone).unwrap();
    for path in files {
        copy(&repo.join(path), &clone.join(path));
    }
    let bin = root.path().join("bin");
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

/// Runs one block's script in `clone` with `path` as PATH; a failure names the block (its README
/// line and first line) and carries its stderr and stdout.
fn run_block(block: &Block, script: &str, clone: &Path, path: &str) -> Result<(), String> {
    let out = Command::new("bash")
        .args(["-euo", "pipefail", "-c", script])
        .current_dir(clone)
        .env("PATH", path)
        // `golden bless` is refused under CI by design; the examples run as on a clone.
        .env_remove("CI")
        .stdin(Stdio::null())
        .output()
        .expect("bash runs");
    let name = format!("README.md line {}: block `{}`", block.line, block.first_line());
    if !out.status.success() {
        return Err(format!(
            "{name} failed ({})\n--- stderr ---\n{}\n--- stdout ---\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr),
            String::from_utf8_lossy(&out.stdout),
        ));
    }
    match outputs(script).into_iter().find(|file| !clone.join(file).exists()) {
        Some(file) => Err(format!("{name} succeeded but did not write {file}")),
        None => Ok(()),
    }
}

#[test]
fn every_readme_shell_example_runs_in_order_on_a_fresh_clone() {
    let started = Instant::now();
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let blocks = sh_blocks(&readme);
    assert!(blocks.len() >= 10, "README.md has {} ```sh blocks; the examples are gone", blocks.len());
    let (root, clone, bin) = scratch_clone_of(FROM_THE_CLONE);
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let (mut ran, mut skipped) = (0, Vec::new());
    for block in &blocks {
        let script = match plan(block) {
            Plan::Run(script) => script,
            Plan::Skip(why) => {
                eprintln!("README.md line {}: skipped `{}`: {why}", block.line, block.first_line());
                skipped.push(block.first_line().to_owned());
                continue;
            }
            Plan::Unknown(line) => panic!(
                "README.md line {}: block `{}` calls cargo as `{line}`, which this test does not \
                 know: add the block to SKIPPED, or write it as `{CARGO_RUN}...`",
                block.line,
                block.first_line()
            ),
        };
        let start = Instant::now();
        if let Err(failure) = run_block(block, &script, &clone, &path) {
            let _ = root.keep(); // Left for a look at what the block did.
            panic!("{failure}; scratch clone left in {}", clone.display());
        }
        eprintln!(
            "README.md line {}: {:.1} s `{}`",
            block.line,
            start.elapsed().as_secs_f64(),
            block.first_line()
        );
        ran += 1;
    }
    let expected: Vec<&str> = SKIPPED.iter().map(|(text, _)| *text).collect();
    assert_eq!(skipped, expected, "exactly the listed cargo blocks are skipped, once each");
    assert_eq!(ran + skipped.len(), blocks.len());
    eprintln!("{ran} blocks ran, {} skipped, in {:.1} s", skipped.len(), started.elapsed().as_secs_f64());
}

#[test]
fn blocks_are_found_named_and_rewritten() {
    let readme = "intro\n```sh\ncargo run --release -- sheet --out a.png\n```\n```text\nnot run\n```\n\
                  ```sh\ncargo test --release\n```\n";
    let blocks = sh_blocks(readme);
    assert_eq!(blocks.len(), 2);
    assert_eq!((blocks[0].line, blocks[0].first_line()), (3, "cargo run --release -- sheet --out a.png"));
    assert_eq!(plan(&blocks[0]), Plan::Run("yanimoji sheet --out a.png".into()));
    assert_eq!(plan(&blocks[1]), Plan::Skip(SKIPPED[0].1));
    assert_eq!(outputs("yanimoji map --out w.jsonl\nyanimoji fit --out -\nx --out \"d/$i\""), ["w.jsonl"]);
    let odd = Block { line: 9, text: "yanimoji synth --out s.jsonl\ncargo build\n".into() };
    assert_eq!(plan(&odd), Plan::Unknown("cargo build".into()));
}

#[test]
fn a_failing_block_is_named_with_its_stderr() {
    let (_root, clone, bin) = scratch_clone_of(&[]);
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let cases = [
        ("yanimoji map --in missing.jsonl --out w.jsonl\n", "missing.jsonl"), // its stderr
        ("false\necho after\n", "exit status: 1"),                            // -e
        ("false | cat\n", "exit status: 1"),                                  // -o pipefail
        ("echo $UNSET_README_VARIABLE\n", "unbound variable"),                // -u
        ("true --out b.txt\n", "did not write b.txt"),                        // its --out
        ("yanimoji synth --out -\n", ""),                                     // fine
    ];
    for (text, expected) in cases {
        let block = Block { line: 7, text: text.into() };
        let result = run_block(&block, &block.text, &clone, &path);
        if expected.is_empty() {
            assert_eq!(result, Ok(()), "{text}");
            continue;
        }
        let failure = result.expect_err(text);
        let first = text.lines().next().unwrap();
        assert!(failure.starts_with(&format!("README.md line 7: block `{first}`")), "{failure}");
        assert!(failure.contains(expected), "{failure}");
    }
}
