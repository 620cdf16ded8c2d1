//! Box jitter: dlib's points move by about a pixel for a change of one grey level that the eye
//! cannot see, and the mean over shifted boxes and the mirror image moves far less; with no jitter
//! the points are dlib's own. Needs dlib's 68-point model (`.ci/run` installs it).

use std::path::Path;
use std::sync::OnceLock;

use glam::Vec2;
use yanimoji::detect::{self, BoxJitter, FaceDetector, GreyImage, ShapePredictor};

fn predictor() -> &'static ShapePredictor {
    static PREDICTOR: OnceLock<ShapePredictor> = OnceLock::new();
    PREDICTOR.get_or_init(|| {
        let path = detect::locate_model(None).unwrap_or_else(|e| panic!("{e}"));
        detect::load_predictor(&path).unwrap_or_else(|e| panic!("{e}"))
    })
}

fn fixture(name: &str) -> image::RgbImage {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/detect").join(name);
    image::open(path).unwrap().to_rgb8()
}

/// `image` with one grey level added or taken at pseudo-random pixels (a fixed hash pattern).
fn dithered(image: &GreyImage) -> GreyImage {
    let mut out = image.clone();
    for (i, p) in out.pixels.iter_mut().enumerate() {
        let h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 61;
        *p = match h {
            0 => p.saturating_add(1),
            1 => p.saturating_sub(1),
            _ => *p,
        };
    }
    out
}

fn mean_distance(a: &[Vec2], b: &[Vec2]) -> f32 {
    a.iter().zip(b).map(|(p, q)| p.distance(*q)).sum::<f32>() / a.len() as f32
}

#[test]
fn one_grey_level_moves_dlibs_points_and_the_jittered_mean_far_less() {
    let (mut plain, mut jittered, mut shift) = (0.0, 0.0, 0.0);
    for name in ["render_00_neutral.png", "render_01_smile.png", "render_side_02_surprise.png"] {
        let rgb = fixture(name);
        let face = FaceDetector::frontal().detect(&rgb, 1)[0].face;
        let (image, nudged) = (GreyImage::from_rgb(&rgb), dithered(&GreyImage::from_rgb(&rgb)));
        assert_ne!(image, nudged);
        let none = BoxJitter::NONE;
        assert_eq!(none.predict(predictor(), &image, face), predictor().predict(&image, face), "{name}");
        plain += mean_distance(
            &none.predict(predictor(), &image, face),
            &none.predict(predictor(), &nudged, face),
        );
        let stable = BoxJitter::STABLE;
        let mean = stable.predict(predictor(), &image, face);
        jittered += mean_distance(&mean, &stable.predict(predictor(), &nudged, face));
        // The mean stays on the face: within a few pixels of dlib's own points.
        shift += mean_distance(&mean, &none.predict(predictor(), &image, face)) / 3.0;
    }
    assert!(plain > 0.3, "one grey level moved dlib's points by only {plain} px in all");
    assert!(jittered < 0.5 * plain, "jittered {jittered} px against dlib's {plain} px");
    assert!(shift < 3.0, "the jittered mean sits {shift} px from dlib's points");
}
