//! Every case of `golden/manifest.toml` as its own test (so a failure names the case), plus the
//! suite's housekeeping: no unreferenced goldens, and goldens that stay small.
//! Artifacts of each case land in `target/golden/<case>/` (`yanimoji golden check` also writes the
//! HTML report).

use std::path::{Path, PathBuf};

use libtest_mimic::{Arguments, Failed, Trial};
use yanimoji::golden::{self, cases, Case, CaseKind, Manifest, OutputKind};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn check(case: &Case) -> Result<(), Failed> {
    let root = root();
    let out = root.join("target/golden");
    let produce = |c: &Case, path: &Path| cases::produce(c, &root, path);
    let result = golden::check_case(case, &root.join("golden"), &out, &produce);
    if result.passed() {
        return Ok(());
    }
    let detail = match (&result.error, &result.comparison) {
        (Some(e), _) => e.clone(),
        (None, Some(c)) => c.failures.join("; "),
        (None, None) => "no result".into(),
    };
    Err(format!("{}: {detail} (artifacts in {})", case.name, result.artifacts.display()).into())
}

fn housekeeping(manifest: &Manifest) -> Result<(), Failed> {
    let dir = root().join("golden");
    let stray = manifest.unreferenced(&dir);
    if !stray.is_empty() {
        return Err(format!("goldens no case references: {stray:?}").into());
    }
    let mut total = 0_u64;
    for entry in walk(&dir) {
        total += std::fs::metadata(&entry)?.len();
    }
    if total > 5_000_000 {
        return Err(format!("golden/ holds {total} bytes, over the 5 MB budget").into());
    }
    for case in &manifest.cases {
        let path = case.golden_path(&dir);
        let Ok(meta) = std::fs::metadata(&path) else { continue };
        if case.output == OutputKind::Png && meta.len() > 32 * 1024 {
            return Err(format!("{} is {} bytes, over 32 KiB", path.display(), meta.len()).into());
        }
        let [w, h] = case.size;
        if case.kind == CaseKind::Render && (w > 256 || h > 256) {
            return Err(format!("{}: {w}×{h} is over 256×256", case.name).into());
        }
    }
    Ok(())
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if path.is_dir() {
            files.extend(walk(&path));
        } else {
            files.push(path);
        }
    }
    files
}

fn main() {
    let args = Arguments::from_args();
    let manifest = Manifest::read(&root().join("golden/manifest.toml")).expect("golden/manifest.toml reads");
    let mut trials: Vec<Trial> = manifest
        .cases
        .iter()
        .map(|case| {
            let case = case.clone();
            Trial::test(format!("golden::{}", case.name), move || check(&case))
        })
        .collect();
    let m = manifest.clone();
    trials.push(Trial::test("golden::housekeeping", move || housekeeping(&m)));
    libtest_mimic::run(&args, trials).exit();
}
