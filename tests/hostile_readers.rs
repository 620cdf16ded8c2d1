//! Arbitrary bytes into every reader: each returns a value or an error, never panics, and never
//! allocates without bound. A proptest stand-in for coverage-guided fuzzing, run by a normal
//! `cargo test` (no nightly toolchain needed).

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use serde_json::Value;
use yanimoji::golden::{validate, Manifest};
use yanimoji::mapper::{Calibration, Profile};
use yanimoji::{Landmarks, Weights};

/// A scratch folder, removed with everything in it when the guard is dropped.
fn scratch() -> tempfile::TempDir {
    let prefix = format!("yanimoji-hostile-readers-{}-", std::process::id());
    tempfile::Builder::new().prefix(&prefix).tempdir().unwrap()
}

/// Writes `bytes` to a fresh file in `dir` for readers that take a path.
fn file_with(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// Numbers a hostile file would hold: ordinary, huge (beyond f32), tiny, negative, integral.
fn nasty_number() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e4f64..1e4,
        Just(1e39),
        Just(-1e39),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        Just(3.4e38),
        Just(0.0),
        any::<f64>().prop_filter("JSON numbers are finite", |v| v.is_finite()),
    ]
}

/// JSON text mixing valid structure with nasty numbers, or plain noise.
fn landmark_json() -> impl Strategy<Value = String> {
    prop_oneof![
        proptest::collection::vec((nasty_number(), nasty_number()), 60..72)
            .prop_map(|pairs| serde_json::to_string(&pairs).unwrap()),
        proptest::collection::vec(nasty_number(), 0..20).prop_map(|v| format!("{{\"chin\": {v:?}}}")),
        "\\PC{0,200}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn landmark_readers_never_panic(text in landmark_json(), bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let path = Path::new("face.json");
        if let Ok(value) = serde_json::from_str::<Value>(&text) {
            let _ = Landmarks::from_json_value(&value, path);
        }
        let _ = Landmarks::from_pts(&text, path);
        let pts = format!("version: 1\nn_points: 68\n{{\n{}\n}}\n", String::from_utf8_lossy(&bytes));
        let _ = Landmarks::from_pts(&pts, path);
        let dir = scratch();
        let _ = yanimoji::landmarks::read_file(&file_with(&dir, "face.json", text.as_bytes()));
    }

    #[test]
    fn weights_readers_never_panic(text in "\\PC{0,120}", v in nasty_number(), name in "[A-Za-z_]{0,12}") {
        let _ = Weights::parse_list(&text);
        let _ = Weights::parse_list(&format!("{name}={v}"));
        let _ = Weights::from_json_value(&serde_json::json!({ name: v }));
        if let Ok(value) = serde_json::from_str::<Value>(&text) {
            let _ = Weights::from_json_value(&value);
        }
    }

    #[test]
    fn sequence_and_calibration_readers_never_panic(
        lines in proptest::collection::vec((nasty_number(), nasty_number(), "\\PC{0,40}"), 1..6),
    ) {
        let text: String = lines
            .iter()
            .map(|(t, x, junk)| {
                let points: Vec<[f64; 2]> = (0..68).map(|i| [*x + f64::from(i), *t]).collect();
                format!(
                    "{{\"frame\": 0, \"t\": {t}, \"landmarks\": {}, \"camera\": {{\"width_px\": 640, \"height_px\": 480, \"focal_px\": {x}, \"principal_px\": [{x}, {t}]}}}}{junk}\n",
                    serde_json::to_string(&points).unwrap()
                )
            })
            .collect();
        let dir = scratch();
        let _ = yanimoji::mapper::input::read(&file_with(&dir, "seq.jsonl", text.as_bytes()), 30.0);
        let _ = Calibration::load(&file_with(&dir, "cal.json", text.as_bytes()));
        let _ = Profile::from_json_str(&text, Path::new("p.json"));
    }

    #[test]
    fn manifest_reader_never_panics(
        spp in any::<u32>(), w in any::<u32>(), h in any::<u32>(), yaw in nasty_number(),
        tol in nasty_number(), reason in "\\PC{0,8}", name in "\\PC{0,12}", count in any::<u32>(),
    ) {
        let text = format!(
            "[[case]]\nname = {name:?}\nspp = {spp}\nsize = [{w}, {h}]\nyaw = {yaw:?}\ncount = {count}\n\
             kind = \"roundtrip_sheet\"\ntolerance = {{ hard_cap = {tol:?}, reason = {reason:?} }}\n"
        );
        if let Ok(manifest) = toml::from_str::<Manifest>(&text) {
            for case in &manifest.cases {
                let _ = validate::case(case);
            }
        }
        let dir = scratch();
        let _ = Manifest::read(&file_with(&dir, "manifest.toml", text.as_bytes()));
    }

    #[test]
    fn model_readers_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let _ = yanimoji::detect::ShapePredictor::from_bytes(&bytes);
        let _ = yanimoji::detect::FaceDetector::from_bytes(&bytes);
        let dir = scratch();
        let mut glb = b"glTF\x02\0\0\0".to_vec();
        glb.extend_from_slice(&bytes);
        let _ = yanimoji::avatar::load(&file_with(&dir, "fuzz.glb", &glb));
        let _ = yanimoji::avatar::load(&file_with(&dir, "fuzz.gltf", &bytes));
    }
}

#[test]
fn the_bundled_avatar_survives_truncation_at_every_kilobyte() {
    let bytes =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join(yanimoji::avatar::BUNDLED_PATH)).unwrap();
    let dir = scratch();
    for end in (0..bytes.len()).step_by(1024) {
        let _ = yanimoji::avatar::load(&file_with(&dir, "cut.glb", &bytes[..end]));
    }
}
