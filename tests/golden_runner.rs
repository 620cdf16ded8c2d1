//! The golden runner itself: missing goldens fail, blessing writes and is refused under CI, and a
//! check run leaves results.json, a report and per-case artifacts. Uses a stand-in producer that
//! draws synthetic images, so it tests the runner, not the renderer.

mod common;

use common::{disc_producer as producer, temp_dir};
use yanimoji::golden::{self, Blessed, Manifest};

fn manifest() -> Manifest {
    toml::from_str(
        "[[case]]\nname = \"disc\"\nsize = [32, 32]\n[[case]]\nname = \"bright_disc\"\nsize = [32, 32]\n",
    )
    .unwrap()
}

#[test]
fn check_bless_and_report() {
    let root = temp_dir("run");
    let (goldens, out) = (root.path().join("golden"), root.path().join("out"));
    std::fs::create_dir_all(&goldens).unwrap();
    let m = manifest();
    let cases = m.select(&[]).unwrap();
    let same = producer(1.0);

    let first = golden::check(&m, &cases, &goldens, &out, &same).unwrap();
    assert_eq!(first.exit_code(), 2, "missing goldens are errors");
    assert!(first.cases.iter().all(|c| c.error.as_deref().unwrap_or("").contains("missing")));

    if std::env::var_os("CI").is_none() {
        let blessed = golden::bless(&cases, &goldens, &root.path().join("scratch"), &same).unwrap();
        assert!(matches!(blessed[0], Blessed::Created(_)));
        let again = golden::bless(&cases, &goldens, &root.path().join("scratch"), &same).unwrap();
        assert!(matches!(again[0], Blessed::Unchanged(_)));

        let ok = golden::check(&m, &cases, &goldens, &out, &same).unwrap();
        assert_eq!(ok.exit_code(), 0);
        let darker = producer(0.9);
        let bad = golden::check(&m, &cases, &goldens, &out, &darker).unwrap();
        assert_eq!(bad.exit_code(), 1);
        for name in ["expected.png", "actual.png", "actual_view.png", "diff.png", "strip.png"] {
            assert!(out.join("disc").join(name).is_file(), "{name}");
        }
        let results: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
        assert_eq!(results["cases"][0]["verdict"], "different");
        let html = std::fs::read_to_string(out.join("report.html")).unwrap();
        assert!(html.contains("data:image/png;base64,") && html.contains("swipe") && html.contains("disc"));

        std::fs::write(goldens.join("stray.png"), b"x").unwrap();
        let stray = golden::check(&m, &cases, &goldens, &out, &same).unwrap();
        assert_eq!(stray.unreferenced, vec![goldens.join("stray.png")]);
        let updated = golden::bless(&cases[..1], &goldens, &root.path().join("scratch"), &darker).unwrap();
        assert!(matches!(updated[0], Blessed::Updated(_)));
    }
}

#[test]
fn blessing_is_refused_under_ci() {
    let root = temp_dir("ci");
    let m = manifest();
    let cases = m.select(&[]).unwrap();
    // Run the refusal in a child process so the variable does not leak into other tests.
    if std::env::var_os("YANIMOJI_BLESS_CHILD").is_some() {
        let err =
            golden::bless(&cases, root.path(), &root.path().join("scratch"), &producer(1.0)).unwrap_err();
        assert!(err.to_string().contains("CI"), "{err}");
        assert!(!root.path().join("disc.png").exists());
        return;
    }
    let status = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["blessing_is_refused_under_ci", "--exact", "--nocapture"])
        .env("CI", "true")
        .env("YANIMOJI_BLESS_CHILD", "1")
        .status()
        .unwrap();
    assert!(status.success());
}
