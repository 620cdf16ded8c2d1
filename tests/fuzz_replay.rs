//! Replays every fuzz finding (`fuzz/regressions/<target>/`) and the minimised corpus
//! (`fuzz/corpus/<target>/`) through the same `yanimoji::fuzz_api` calls the fuzz targets make,
//! on the stable toolchain: none may panic, and each finding must now be refused or read cleanly.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use yanimoji::fuzz_api;

/// The folder `fuzz_api` writes its scratch files in (for readers that take a path) and leaves
/// behind, as the fuzz targets need: `$TMPDIR/yanimoji-fuzz-PID`.
fn fuzz_api_scratch() -> PathBuf {
    std::env::temp_dir().join(format!("yanimoji-fuzz-{}", std::process::id()))
}

/// Held by each test here that calls into `fuzz_api`: the tests share its scratch folder, so the
/// last of them to finish (pass or fail) removes it.
struct FuzzApiScratch;

static FUZZ_API_USERS: Mutex<usize> = Mutex::new(0);

impl FuzzApiScratch {
    fn hold() -> Self {
        *FUZZ_API_USERS.lock().unwrap_or_else(PoisonError::into_inner) += 1;
        Self
    }
}

impl Drop for FuzzApiScratch {
    fn drop(&mut self) {
        let mut users = FUZZ_API_USERS.lock().unwrap_or_else(PoisonError::into_inner);
        *users -= 1;
        if *users == 0 {
            let _ = std::fs::remove_dir_all(fuzz_api_scratch());
        }
    }
}

/// A fuzz target's calls, as in `fuzz/fuzz_targets/<target>.rs`.
fn target(name: &str) -> fn(&[u8]) {
    match name {
        "avatar" => |d| {
            fuzz_api::avatar(d);
        },
        "landmarks" => |d| {
            fuzz_api::pts(d);
            fuzz_api::landmarks_json(d);
            fuzz_api::landmark_file(d);
            fuzz_api::landmark_jsonl(d);
            fuzz_api::openface_csv(d);
        },
        "weights" => |d| {
            fuzz_api::weights_text(d);
            fuzz_api::weights_json(d);
            fuzz_api::sequence_lines(d);
        },
        "golden_manifest" => |d| {
            fuzz_api::golden_manifest(d);
        },
        "calibration" => |d| {
            fuzz_api::seed_profile(d);
            fuzz_api::seed_calibration(d);
            fuzz_api::solver_calibration(d);
            fuzz_api::detector_profile(d);
        },
        "dlib_model" => |d| {
            fuzz_api::dlib_model(d);
        },
        "predictor" => |d| {
            fuzz_api::predictor(d);
        },
        "compare_images" => |d| {
            fuzz_api::compare_images(d);
        },
        other => panic!("fuzz/{other}: no such target in this test (add it to `target`)"),
    }
}

const TARGETS: [&str; 8] = [
    "avatar",
    "landmarks",
    "weights",
    "golden_manifest",
    "calibration",
    "dlib_model",
    "predictor",
    "compare_images",
];

fn files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut files: Vec<PathBuf> =
        entries.filter_map(Result::ok).map(|e| e.path()).filter(|p| p.is_file()).collect();
    files.sort();
    files
}

fn replay(kind: &str) -> usize {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz").join(kind);
    let mut count = 0;
    for name in TARGETS {
        let run = target(name);
        for file in files(&root.join(name)) {
            let bytes = std::fs::read(&file).unwrap();
            let outcome = std::panic::catch_unwind(|| run(&bytes));
            assert!(outcome.is_ok(), "{} made a reader panic", file.display());
            count += 1;
        }
    }
    count
}

#[test]
fn every_regression_replays_without_a_panic() {
    let _scratch = FuzzApiScratch::hold();
    // The findings stay: an empty directory would mean they were lost.
    assert!(replay("regressions") > 0, "fuzz/regressions is empty");
}

#[test]
fn the_minimised_corpus_replays_without_a_panic() {
    let _scratch = FuzzApiScratch::hold();
    assert!(replay("corpus") > 0, "fuzz/corpus is empty");
}

#[test]
fn every_target_directory_is_replayed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    for kind in ["corpus", "regressions"] {
        for entry in std::fs::read_dir(root.join(kind)).unwrap() {
            let name = entry.unwrap().file_name().into_string().unwrap();
            assert!(TARGETS.contains(&name.as_str()), "fuzz/{kind}/{name} is not replayed here");
        }
    }
    let targets = std::fs::read_dir(root.join("fuzz_targets")).unwrap().count();
    assert_eq!(targets, TARGETS.len(), "a fuzz target is missing from this test");
}

#[test]
fn the_tiny_predictor_model_is_a_valid_model() {
    let model = fuzz_api::tiny_predictor_model();
    assert!(fuzz_api::dlib_model(&model));
    assert!(!fuzz_api::dlib_model(&model[..model.len() - 1]));
    // Width 16, height 16, a box inside, a gradient.
    let mut input = vec![16, 16];
    for bound in [2i64, 2, 13, 13] {
        input.extend_from_slice(&bound.to_le_bytes());
    }
    input.extend((0..=255).map(|v: u8| v));
    assert!(fuzz_api::predictor(&input));
}

#[test]
fn an_exr_declaring_a_huge_image_is_refused_from_its_header() {
    // Found by compare_images: 18 KB whose header declares a layer the decoder would have
    // allocated in full before reading any data (out of memory under the fuzzer's 2 GB).
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions/compare_images");
    let bytes = std::fs::read(root.join("oom-exr-declared-size")).unwrap();
    let _scratch = FuzzApiScratch::hold();
    assert!(!fuzz_api::compare_images(&bytes));
    assert!(fuzz_api_scratch().is_dir(), "fuzz_api writes where FuzzApiScratch cleans up");
    let dir = tempfile::Builder::new()
        .prefix(&format!("yanimoji-fuzz-replay-exr-{}-", std::process::id()))
        .tempdir()
        .unwrap();
    let exr = dir.path().join("huge.exr");
    std::fs::write(&exr, &bytes[1..]).unwrap();
    let e = yanimoji::compare::Raster::read(&exr).unwrap_err().to_string();
    assert!(e.contains("huge.exr") && e.contains("cap"), "{e}");
}
