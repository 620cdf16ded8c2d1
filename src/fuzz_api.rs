//! Byte-slice entry points into every reader, for the fuzz targets in `fuzz/` and the replay test
//! `tests/fuzz_replay.rs`: one function per reader, each taking arbitrary bytes and returning
//! whether the reader accepted them. None may panic, hang or allocate without bound; that is
//! what the fuzzing checks. Not a stable API (hidden from the documentation), but it keeps the
//! fuzz targets working when the readers themselves stop being public.

use std::path::{Path, PathBuf};

use crate::avatar::MorphWeights;
use crate::compare::{Raster, Tolerance};
use crate::detect::{FaceBox, FaceDetector, GreyImage, ShapePredictor};
use crate::{Landmarks, Weights};

/// A scratch file holding `bytes`, for readers that only take a path: one directory per process
/// and one file name per thread, so parallel tests do not share it.
fn scratch_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("yanimoji-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let thread = format!("{:?}", std::thread::current().id());
    let thread: String = thread.chars().filter(char::is_ascii_digit).collect();
    let path = dir.join(format!("t{thread}-{name}"));
    std::fs::write(&path, bytes).expect("the scratch directory is writable");
    path
}

/// The pretend location of in-memory inputs: a folder that does not exist, so relative glTF
/// URIs resolve to nothing rather than to whatever lies next to the fuzzer.
fn nowhere(name: &str) -> PathBuf {
    Path::new("/nonexistent-yanimoji-fuzz").join(name)
}

/// The glTF/GLB loader on `data`; an accepted avatar is morphed with every target at once and its
/// landmark anchors evaluated.
pub fn avatar(data: &[u8]) -> bool {
    let Ok(avatar) = crate::avatar::load_bytes(data, &nowhere("fuzz.glb")) else { return false };
    let mut weights = MorphWeights::from(Weights::NEUTRAL);
    weights.by_index = avatar.morph_targets().iter().map(|t| (t.index, 1.0)).collect();
    let posed = avatar.morph(&weights);
    let _ = posed.bounds();
    let _ = avatar.morph_anchors(&weights);
    let _ = avatar.morph_anchors(&MorphWeights::from(Weights::NEUTRAL));
    true
}

/// The iBUG `.pts` reader.
pub fn pts(data: &[u8]) -> bool {
    Landmarks::from_pts(&String::from_utf8_lossy(data), &nowhere("fuzz.pts")).is_ok()
}

/// The `face_recognition` / plain-array JSON landmark reader.
pub fn landmarks_json(data: &[u8]) -> bool {
    let Ok(value) = serde_json::from_slice::<serde_json::Value>(data) else { return false };
    Landmarks::from_json_value(&value, &nowhere("fuzz.json")).is_ok()
}

/// A landmark file as `map --in` reads one (format chosen from the content, BOM stripped).
pub fn landmark_file(data: &[u8]) -> bool {
    crate::landmarks::read_file(&scratch_file("face.txt", data)).is_ok()
}

/// The synth/detect JSON Lines sequence reader, then the acceptance of its bad frames.
pub fn landmark_jsonl(data: &[u8]) -> bool {
    let Ok(sequence) = crate::mapper::input::read(&scratch_file("seq.jsonl", data), 30.0) else {
        return false;
    };
    sequence.accept(crate::mapper::input::LeadIn::Calibrates).is_ok()
}

/// The OpenFace CSV reader.
pub fn openface_csv(data: &[u8]) -> bool {
    let text = String::from_utf8_lossy(data);
    crate::mapper::openface::read(&nowhere("fuzz.csv"), &text).is_ok()
}

/// `--weights` text (`JawOpen=0.5,Smile`).
pub fn weights_text(data: &[u8]) -> bool {
    Weights::parse_list(&String::from_utf8_lossy(data)).is_ok()
}

/// `--weights-file` JSON.
pub fn weights_json(data: &[u8]) -> bool {
    let Ok(value) = serde_json::from_slice::<serde_json::Value>(data) else { return false };
    Weights::from_json_value(&value).is_ok()
}

/// Every non-empty line of a weights sequence (`render --sequence`, `animate --in`); accepted when all are.
pub fn sequence_lines(data: &[u8]) -> bool {
    let text = String::from_utf8_lossy(data);
    let mut all = true;
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        all &= crate::mapper::weights_input::parse_line(line).is_ok();
    }
    all
}

/// The golden manifest reader (TOML, then every case validated), and each case's weights.
pub fn golden_manifest(data: &[u8]) -> bool {
    let Ok(manifest) = crate::golden::Manifest::read(&scratch_file("manifest.toml", data)) else {
        return false;
    };
    for case in &manifest.cases {
        let _ = crate::golden::validate::weights(case);
        let _ = case.golden_path(Path::new("golden"));
        let _ = case.tolerance();
    }
    true
}

/// The seed mapper's profile JSON.
pub fn seed_profile(data: &[u8]) -> bool {
    crate::mapper::Profile::from_json_str(&String::from_utf8_lossy(data), &nowhere("profile.json")).is_ok()
}

/// The seed mapper's calibration file.
pub fn seed_calibration(data: &[u8]) -> bool {
    crate::mapper::Calibration::load(&scratch_file("calibration.json", data)).is_ok()
}

/// The solver's calibration file, restored into a solver of the bundled avatar (640×480 camera).
/// One solver serves every call (building one per input would dominate the run time); each load
/// replaces what the previous one restored.
pub fn solver_calibration(data: &[u8]) -> bool {
    use crate::mapper::solve::Solve;
    use std::sync::{Mutex, OnceLock, PoisonError};
    static SOLVE: OnceLock<Option<Mutex<Solve>>> = OnceLock::new();
    let solve = SOLVE.get_or_init(|| {
        let avatar = crate::avatar::load(Path::new(crate::avatar::BUNDLED_PATH)).ok()?;
        let model = crate::landmark_model::LandmarkModel::from_avatar(&avatar).ok()?;
        let camera = crate::mapper::solve::image_camera(640, 480, None);
        Some(Mutex::new(Solve::new(model, &camera, Default::default())))
    });
    let Some(solve) = solve else { return false };
    let path = scratch_file("solve.json", data);
    solve.lock().unwrap_or_else(PoisonError::into_inner).load_calibration(&path).is_ok()
}

/// The detector profile JSON (`--detector-profile`).
pub fn detector_profile(data: &[u8]) -> bool {
    let Ok(profile) = crate::mapper::solve::DetectorProfile::from_json(&String::from_utf8_lossy(data)) else {
        return false;
    };
    let _ = profile.fingerprint();
    let _ = profile.landmark_weights();
    true
}

/// dlib's model reader, as a shape predictor and as a face detector; an accepted predictor
/// places its points on a small test image.
pub fn dlib_model(data: &[u8]) -> bool {
    let predictor = ShapePredictor::from_bytes(data);
    let detector = FaceDetector::from_bytes(data);
    if let Ok(predictor) = &predictor {
        let image = GreyImage { width: 16, height: 16, pixels: (0..=255).collect() };
        let _ = predictor.predict(&image, FaceBox { left: 2, top: 2, right: 13, bottom: 13 });
    }
    if let Ok(detector) = &detector {
        let _ = detector.detect(&image::RgbImage::new(16, 16), 0);
    }
    predictor.is_ok() || detector.is_ok()
}

/// A small valid shape predictor in dlib's format: 68 parts, two cascades of two depth-1 trees,
/// four feature pixels each. The seed of the `dlib_model` corpus and the model of [`predictor`].
#[must_use]
pub fn tiny_predictor_model() -> Vec<u8> {
    fn int(out: &mut Vec<u8>, value: i64) {
        let magnitude = value.unsigned_abs();
        let size = (8 - magnitude.leading_zeros() as usize / 8).max(1);
        out.push(size as u8 | if value < 0 { 0x80 } else { 0 });
        out.extend_from_slice(&magnitude.to_le_bytes()[..size]);
    }
    // A float as dlib writes it: an integer mantissa over 2^10.
    fn float(out: &mut Vec<u8>, value: f32) {
        int(out, (value * 1024.0).round() as i64);
        int(out, -10);
    }
    fn column(out: &mut Vec<u8>, values: &[f32]) {
        int(out, -(values.len() as i64));
        int(out, -1);
        values.iter().for_each(|&v| float(out, v));
    }
    let parts = 68;
    let shape: Vec<f32> = (0..parts).flat_map(|i| [(i % 9) as f32 / 9.0, (i / 9) as f32 / 8.0]).collect();
    let mut out = Vec::new();
    int(&mut out, 1); // version
    column(&mut out, &shape);
    let cascades = 2;
    let features = 4;
    int(&mut out, cascades);
    for c in 0..cascades {
        int(&mut out, 2); // trees
        for t in 0..2 {
            int(&mut out, 1); // splits
            int(&mut out, t);
            int(&mut out, t + 2);
            float(&mut out, 0.0);
            int(&mut out, 2); // leaves
            for l in 0..2 {
                let step = 0.01 * (c + t + l) as f32 - 0.02;
                column(&mut out, &vec![step; 2 * parts]);
            }
        }
    }
    int(&mut out, cascades);
    for _ in 0..cascades {
        int(&mut out, features);
        (0..features).for_each(|f| int(&mut out, f * 17));
    }
    int(&mut out, cascades);
    for _ in 0..cascades {
        int(&mut out, features);
        for f in 0..features {
            float(&mut out, 0.05 * f as f32);
            float(&mut out, -0.05 * f as f32);
        }
    }
    out
}

/// The shape predictor (the [`tiny_predictor_model`]) and the face detector on a fuzzed grey
/// image and face box. Layout: width and height (one byte each, at most 64), four little-endian
/// `i64` box bounds (left, top, right, bottom), then the pixels (missing ones are 0).
pub fn predictor(data: &[u8]) -> bool {
    use std::sync::OnceLock;
    static MODEL: OnceLock<ShapePredictor> = OnceLock::new();
    let model = MODEL.get_or_init(|| ShapePredictor::from_bytes(&tiny_predictor_model()).expect("valid"));
    let Some((&[w, h], rest)) = data.split_first_chunk::<2>() else { return false };
    let (width, height) = (usize::from(w % 65), usize::from(h % 65));
    let mut bound = [0i64; 4];
    let mut rest = rest;
    for b in &mut bound {
        let Some((bytes, tail)) = rest.split_first_chunk::<8>() else { return false };
        *b = i64::from_le_bytes(*bytes);
        rest = tail;
    }
    let mut pixels = rest.to_vec();
    pixels.resize(width * height, 0);
    let face = FaceBox { left: bound[0], top: bound[1], right: bound[2], bottom: bound[3] };
    let points = model.predict(&GreyImage { width, height, pixels: pixels.clone() }, face);
    let rgb = image::RgbImage::from_fn(width as u32, height as u32, |x, y| {
        let v = pixels[y as usize * width + x as usize];
        image::Rgb([v, v, v])
    });
    static DETECTOR: OnceLock<FaceDetector> = OnceLock::new();
    let _ = DETECTOR.get_or_init(FaceDetector::frontal).detect(&rgb, 0);
    points.iter().all(|p| p.is_finite())
}

/// The golden comparison on a fuzzed image: the first byte's low bit picks PNG or EXR for the
/// rest; an image that decodes is compared with itself and with a brightened copy, as the golden
/// gate and its report do. FLIP runs on images up to [`FLIP_MAX_PIXELS`] only: its filters cost
/// thousands of operations a pixel, which is a fuzzer's time, not a defect (golden cases are
/// size-capped).
pub fn compare_images(data: &[u8]) -> bool {
    let Some((&kind, image)) = data.split_first() else { return false };
    let name = if kind & 1 == 0 { "image.png" } else { "image.exr" };
    let Ok(raster) = Raster::read(&scratch_file(name, image)) else { return false };
    let mut other = raster.clone();
    for (_, values) in &mut other.channels {
        values.iter_mut().step_by(7).for_each(|v| *v += 0.25);
    }
    let small = raster.width.saturating_mul(raster.height) <= FLIP_MAX_PIXELS;
    let tolerance = Tolerance { flip_mean: small.then_some(0.1), ..Tolerance::default() };
    let _ = crate::compare::compare(&raster, &raster, &tolerance).verdict();
    let _ = crate::compare::compare(&raster, &other, &tolerance).verdict();
    let _ = crate::compare::difference_heat_map(&raster, &other, 16.0);
    true
}

/// The largest image [`compare_images`] runs FLIP on.
pub const FLIP_MAX_PIXELS: usize = 64 * 64;
