//! The committed avatar, and a take `yanimoji animate` writes on it, pass the Khronos
//! glTF-Validator with no errors and no warnings.
//! The validator is the npm package `gltf-validator`; `.ci/run` installs it and points
//! `YANIMOJI_GLTF_VALIDATOR` at its package folder.

use std::process::Command;

const SCRIPT: &str = r#"
const validator = require(process.argv[1]);
const bytes = new Uint8Array(require('fs').readFileSync(process.argv[2]));
validator.validateBytes(bytes, { maxIssues: 1000 })
  .then((report) => console.log(JSON.stringify(report.issues)))
  .catch((error) => { console.error(String(error)); process.exit(2); });
"#;

/// The validator's issues for `glb`, or `None` (skipped) outside CI without the validator.
fn validate(glb: &std::path::Path) -> Option<serde_json::Value> {
    let Some(validator) = std::env::var_os("YANIMOJI_GLTF_VALIDATOR") else {
        assert!(std::env::var_os("CI").is_none(), "CI must set YANIMOJI_GLTF_VALIDATOR (see .ci/run)");
        eprintln!("notice: YANIMOJI_GLTF_VALIDATOR is not set; skipping the glTF-Validator check");
        return None;
    };
    let output =
        Command::new("node").arg("-e").arg(SCRIPT).arg(&validator).arg(glb).output().expect("node runs");
    assert!(output.status.success(), "validator failed: {}", String::from_utf8_lossy(&output.stderr));
    let issues: serde_json::Value = serde_json::from_slice(&output.stdout).expect("validator prints JSON");
    for message in issues["messages"].as_array().into_iter().flatten() {
        eprintln!("{}: {} ({})", message["code"], message["message"], message["pointer"]);
    }
    assert_eq!(issues["numErrors"], 0, "errors: {issues}");
    assert_eq!(issues["numWarnings"], 0, "warnings: {issues}");
    eprintln!("glTF-Validator: {} infos, {} hints", issues["numInfos"], issues["numHints"]);
    Some(issues)
}

#[test]
fn the_bundled_avatar_has_no_validator_errors_or_warnings() {
    validate(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/avatars/yanimoji-head.glb")));
}

#[test]
fn an_animated_take_has_no_validator_errors_or_warnings() {
    let dir = tempfile::Builder::new()
        .prefix(&format!("yanimoji-validator-take-{}-", std::process::id()))
        .tempdir()
        .unwrap();
    let (seq, take) = (dir.path().join("seq.jsonl"), dir.path().join("take.glb"));
    let yanimoji = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).output().unwrap();
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    };
    yanimoji(&["synth", "--frames", "60", "--seed", "2", "--out", seq.to_str().unwrap()]);
    yanimoji(&["animate", "--in", seq.to_str().unwrap(), "--out", take.to_str().unwrap()]);
    if let Some(issues) = validate(&take) {
        assert!(issues.is_object());
    }
}
