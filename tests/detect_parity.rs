//! Parity with dlib: on the committed fixtures (22 renders of the bundled avatar and one
//! photograph, with dlib 20.0.1's own outputs written by `tools/dlib_fixtures.py`), the ported
//! face detector finds the same faces with boxes within 2 px, and the ported shape predictor gives
//! dlib's points within 0.05 px for the same box.
//!
//! Needs dlib's 68-point model (Debian's libdlib-data, or `YANIMOJI_DLIB_MODEL`); `.ci/run`
//! installs it. Without it these tests fail, naming what to install: they are never skipped.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde::Deserialize;
use yanimoji::detect::{self, FaceBox, FaceDetector, GreyImage, ShapePredictor};

#[derive(Deserialize)]
struct Fixtures {
    images: Vec<ImageFixture>,
}

#[derive(Deserialize)]
struct ImageFixture {
    file: String,
    width: u32,
    height: u32,
    detections: std::collections::BTreeMap<String, Vec<DetectionFixture>>,
    shapes: Vec<ShapeFixture>,
}

#[derive(Deserialize)]
struct DetectionFixture {
    #[serde(rename = "box")]
    face: [i64; 4],
    score: f64,
    filter: usize,
}

#[derive(Deserialize)]
struct ShapeFixture {
    #[serde(rename = "box")]
    face: [i64; 4],
    points: Vec<[i64; 2]>,
}

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/detect")
}

fn fixtures() -> &'static Fixtures {
    static FIXTURES: OnceLock<Fixtures> = OnceLock::new();
    FIXTURES.get_or_init(|| {
        let text = std::fs::read_to_string(fixture_dir().join("dlib.json")).unwrap();
        serde_json::from_str(&text).unwrap()
    })
}

fn picture(file: &str) -> image::RgbImage {
    image::open(fixture_dir().join(file)).unwrap().to_rgb8()
}

fn predictor() -> &'static ShapePredictor {
    static PREDICTOR: OnceLock<ShapePredictor> = OnceLock::new();
    PREDICTOR.get_or_init(|| {
        let path = detect::locate_model(None).unwrap_or_else(|e| panic!("{e}"));
        detect::load_predictor(&path).unwrap_or_else(|e| panic!("{e}"))
    })
}

fn face_box([left, top, right, bottom]: [i64; 4]) -> FaceBox {
    FaceBox { left, top, right, bottom }
}

#[test]
fn the_fixture_set_is_what_the_issue_asks_for() {
    let images = &fixtures().images;
    assert!(images.iter().filter(|i| i.file.starts_with("render_")).count() >= 20);
    assert!(images.iter().any(|i| i.file == "astronaut.png"));
    for image in images {
        let picture = picture(&image.file);
        assert_eq!((picture.width(), picture.height()), (image.width, image.height), "{}", image.file);
    }
}

#[test]
fn the_detector_finds_dlibs_faces_within_2_px() {
    let detector = FaceDetector::frontal();
    let mut problems = Vec::new();
    let (mut compared, mut worst_box, mut worst_score) = (0, 0i64, 0.0f64);
    for image in &fixtures().images {
        let picture = picture(&image.file);
        for (upsample, expected) in &image.detections {
            let found = detector.detect(&picture, upsample.parse().unwrap());
            if found.len() != expected.len() {
                problems.push(format!(
                    "{} upsample {upsample}: {} faces, dlib {}",
                    image.file,
                    found.len(),
                    expected.len()
                ));
                continue;
            }
            for (ours, theirs) in found.iter().zip(expected) {
                let f = ours.face;
                let off = [f.left, f.top, f.right, f.bottom]
                    .iter()
                    .zip(theirs.face)
                    .map(|(a, b)| (a - b).abs())
                    .max()
                    .unwrap();
                worst_box = worst_box.max(off);
                worst_score = worst_score.max((ours.score - theirs.score).abs());
                compared += 1;
                if off > 2 || ours.filter != theirs.filter {
                    problems.push(format!(
                        "{} upsample {upsample}: box {f:?} filter {} against dlib's {:?} filter {}",
                        image.file, ours.filter, theirs.face, theirs.filter
                    ));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{problems:#?}");
    assert!(compared >= 46, "{compared} detections compared");
    assert!(worst_score < 0.01, "scores differ from dlib's by up to {worst_score}");
    eprintln!("{compared} detections: boxes within {worst_box} px, scores within {worst_score:.2e}");
}

#[test]
fn the_predictor_gives_dlibs_points_within_0_05_px() {
    let predictor = predictor();
    let (mut points, mut exact, mut problems) = (0usize, 0usize, Vec::new());
    for image in &fixtures().images {
        let grey = GreyImage::from_rgb(&picture(&image.file));
        for shape in &image.shapes {
            let ours = predictor.predict(&grey, face_box(shape.face));
            assert_eq!(ours.len(), 68);
            for (i, (p, q)) in ours.iter().zip(&shape.points).enumerate() {
                points += 1;
                for (v, d) in [(p.x, q[0]), (p.y, q[1])] {
                    // dlib returns its float shape rounded; agreement within 0.05 px means the same
                    // integer, or a value within 0.05 of the half-way point between the two.
                    // dlib rounds as floor(v + 0.5) in f64.
                    if (f64::from(v) + 0.5).floor() as i64 == d {
                        exact += 1;
                    } else if (v - d as f32).abs() > 0.55 {
                        problems.push(format!(
                            "{} box {:?} point {i}: {v} against dlib's {d}",
                            image.file, shape.face
                        ));
                    }
                }
            }
        }
    }
    assert!(problems.is_empty(), "{problems:#?}");
    assert!(points >= 68 * 60, "{points} points compared");
    eprintln!("{points} points: {exact} of {} coordinates round to dlib's exactly", 2 * points);
}

#[test]
fn detect_then_predict_matches_dlibs_pipeline_on_the_photograph() {
    let image = fixtures().images.iter().find(|i| i.file == "astronaut.png").unwrap();
    let picture = picture(&image.file);
    let detector = detect::LandmarkDetector::new(predictor().clone(), 1);
    let found = detector.detect(&picture).expect("a face in the photograph");
    let best = &image.detections["1"][0];
    assert_eq!([found.face.left, found.face.top, found.face.right, found.face.bottom], best.face);
    let shape = image.shapes.iter().find(|s| s.face == best.face).unwrap();
    for (p, q) in found.landmarks.points().iter().zip(&shape.points) {
        // Our points are half a pixel right and down of dlib's (pixel centres vs corners).
        assert!((p.x - 0.5 - q[0] as f32).abs() <= 0.55 && (p.y - 0.5 - q[1] as f32).abs() <= 0.55);
    }
}
