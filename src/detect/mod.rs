//! A real 68-point landmark detector: dlib's ensemble-of-regression-trees shape predictor and
//! its fHOG frontal face detector, ported to Rust and checked against dlib's own outputs.
//!
//! The 68-point model is dlib's `shape_predictor_68_face_landmarks.dat` (not shipped: it was trained
//! on iBUG 300-W, whose licence excludes commercial use). The face detector's weights are compiled
//! in (`frontal_face_detector.dat`, written by dlib itself, Boost Software License 1.0).
//!
//! Conventions: dlib's integer pixel (x, y) is a pixel's centre and its rectangles are inclusive;
//! this crate's pixel (i, j) covers [i, i+1), so a dlib point (x, y) is our (x + 0.5, y + 0.5).
//! [`FaceBox`] keeps dlib's convention, so boxes read and written match dlib's.

mod box_jitter;
mod detector;
mod fhog;
mod filters;
mod grey;
mod leaves;
mod model;
mod predictor;
mod predictor_model;
mod pyramid;
mod serialize;
mod simd;
mod svd;
mod types;

use std::path::{Path, PathBuf};

use glam::Vec2;

pub use box_jitter::BoxJitter;
pub use detector::FaceDetector;
pub use predictor::ShapePredictor;
pub use serialize::FormatError;
pub use types::{Detection, FaceBox, GreyImage};

use crate::landmarks::Landmarks;

/// Where the 68-point model is looked for when neither `--model` nor the environment names it
/// (Debian's package `libdlib-data` installs it there).
pub const DEFAULT_MODEL_PATH: &str = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
/// The environment variable that names the model.
pub const MODEL_ENV: &str = "YANIMOJI_DLIB_MODEL";
/// Largest model file read (dlib's 68-point model is 99.7 MB).
pub const MAX_MODEL_BYTES: u64 = 512 << 20;

/// Why the 68-point model could not be had.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// No file at any of the places searched.
    #[error(
        "no dlib 68-point model (shape_predictor_68_face_landmarks.dat) found; looked at: {}. \
         Install Debian's package libdlib-data, or give --model PATH or {MODEL_ENV}=PATH",
        .searched.join("; ")
    )]
    NotFound {
        /// Each place and why it did not serve.
        searched: Vec<String>,
    },
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a dlib shape predictor, or is damaged.
    #[error("{path}: not a usable dlib shape predictor: {problem}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
}

/// The model file: `flag` if given, else `$YANIMOJI_DLIB_MODEL` if set, else
/// [`DEFAULT_MODEL_PATH`]. The first place given decides: a named file that does not exist is an
/// error, not a reason to look further.
///
/// # Errors
/// [`ModelError::NotFound`] listing the places searched.
pub fn locate_model(flag: Option<&Path>) -> Result<PathBuf, ModelError> {
    let env = std::env::var_os(MODEL_ENV).filter(|v| !v.is_empty()).map(PathBuf::from);
    locate_model_in(flag, env.as_deref(), Path::new(DEFAULT_MODEL_PATH))
}

fn locate_model_in(flag: Option<&Path>, env: Option<&Path>, default: &Path) -> Result<PathBuf, ModelError> {
    let mut searched = Vec::new();
    for (what, place) in [("--model", flag), (MODEL_ENV, env), ("the default", Some(default))] {
        match place {
            None => searched.push(format!("{what} (not given)")),
            Some(path) if path.is_file() => return Ok(path.to_path_buf()),
            Some(path) => {
                searched.push(format!("{what} {} (no such file)", path.display()));
                break;
            }
        }
    }
    Err(ModelError::NotFound { searched })
}

/// Reads and checks the shape predictor at `path` (at most [`MAX_MODEL_BYTES`], regular files only).
///
/// # Errors
/// The file cannot be read, is too large, or is not a valid model.
pub fn load_predictor(path: &Path) -> Result<ShapePredictor, ModelError> {
    let io = |source| ModelError::Io { path: path.to_path_buf(), source };
    let meta = std::fs::metadata(path).map_err(io)?;
    let format = |problem: String| ModelError::Format { path: path.to_path_buf(), problem };
    if !meta.is_file() {
        return Err(format("not a regular file".to_owned()));
    }
    if meta.len() > MAX_MODEL_BYTES {
        return Err(format(format!("{} bytes, more than the {MAX_MODEL_BYTES} read", meta.len())));
    }
    let bytes = std::fs::read(path).map_err(io)?;
    ShapePredictor::from_bytes(&bytes).map_err(|e| format(e.to_string()))
}

/// Where a frame's face box came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoxSource {
    /// The face detector found it.
    Detector,
    /// The caller gave it (`--box`).
    Given,
    /// Derived from the previous frame's landmarks, the detector having found nothing.
    Tracked,
}

/// The 68 points found on one image, and the box they were predicted in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Found {
    /// The points, in this crate's pixel convention (x right, y down, pixel i covers [i, i+1)).
    pub landmarks: Landmarks,
    /// The face box (dlib's convention).
    pub face: FaceBox,
    /// The detector's score (`None` for given or tracked boxes).
    pub score: Option<f64>,
    /// Where the box came from.
    pub source: BoxSource,
}

/// The face detector and the shape predictor together: image in, 68 landmarks out.
/// # Example
/// ```
/// // The 68-point model: `--model`, $YANIMOJI_DLIB_MODEL or Debian's libdlib-data.
/// let path = yanimoji::detect::locate_model(None)?;
/// let detector = yanimoji::LandmarkDetector::new(yanimoji::detect::load_predictor(&path)?, 0);
/// let image = image::open(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/detect/render_01_smile.png"))?.to_rgb8();
/// let found = detector.detect(&image).expect("a face");
/// assert!(found.landmarks.interocular_distance() > 20.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct LandmarkDetector {
    faces: FaceDetector,
    predictor: ShapePredictor,
    upsample: u32,
    jitter: BoxJitter,
}

impl LandmarkDetector {
    /// dlib's frontal face detector, run after `upsample` doublings of the image (dlib's Python
    /// examples use 1), then `predictor` in the best-scoring box.
    #[must_use]
    pub fn new(predictor: ShapePredictor, upsample: u32) -> Self {
        Self { faces: FaceDetector::frontal(), predictor, upsample, jitter: BoxJitter::NONE }
    }

    /// The same detector, its points averaged over `jitter`'s boxes around each face's box
    /// ([`BoxJitter::NONE`], the default, gives dlib's own points).
    #[must_use]
    pub fn with_box_jitter(mut self, jitter: BoxJitter) -> Self {
        self.jitter = jitter;
        self
    }

    /// How the points are predicted in a box.
    #[must_use]
    pub fn box_jitter(&self) -> BoxJitter {
        self.jitter
    }

    /// The face detector.
    #[must_use]
    pub fn faces(&self) -> &FaceDetector {
        &self.faces
    }

    /// The shape predictor.
    #[must_use]
    pub fn predictor(&self) -> &ShapePredictor {
        &self.predictor
    }

    /// The points in the best-scoring face, or `None` when the detector finds no face.
    #[must_use]
    pub fn detect(&self, image: &image::RgbImage) -> Option<Found> {
        let best =
            self.faces.detect(image, self.upsample).into_iter().max_by(|a, b| a.score.total_cmp(&b.score))?;
        let landmarks = self.landmarks_in(image, best.face);
        Some(Found { landmarks, face: best.face, score: Some(best.score), source: BoxSource::Detector })
    }

    /// The points predicted in `face`, without detection.
    #[must_use]
    pub fn landmarks_in(&self, image: &image::RgbImage, face: FaceBox) -> Landmarks {
        let grey = GreyImage::from_rgb(image);
        let points = self.jitter.predict(&self.predictor, &grey, face);
        to_landmarks(&points)
    }
}

/// dlib's points as [`Landmarks`]: half a pixel right and down (dlib's integers are pixel centres).
/// Non-finite points (which a valid model cannot produce) become the box corner's.
#[must_use]
pub fn to_landmarks(points: &[Vec2]) -> Landmarks {
    let at = |i: usize| points.get(i).copied().filter(|p| p.is_finite()).unwrap_or(Vec2::ZERO);
    Landmarks::new(std::array::from_fn(|i| at(i) + Vec2::splat(0.5))).expect("finite points")
}

/// The box a tracker would search in, from the last frame's points: a square 1.12 times the
/// points' larger extent, centred 0.13 of its side above their centre. These are the mean
/// relations between dlib's detections and its own predictions on the fixtures' renders
/// (spread 0.08–0.1 of the side), so the predictor sees the face framed as in training.
#[must_use]
pub fn box_around(landmarks: &Landmarks) -> FaceBox {
    let (lo, hi) = landmarks
        .points()
        .iter()
        .fold((Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let side = 1.12 * (hi - lo).max_element();
    let centre = 0.5 * (lo + hi) - Vec2::new(0.5, 0.5 + 0.13 * side);
    // Corners rounded once and the side added, so the box stays square.
    let (left, top) = ((centre.x - 0.5 * side).round() as i64, (centre.y - 0.5 * side).round() as i64);
    let side_px = (side.round() as i64).max(1);
    FaceBox { left, top, right: left + side_px - 1, bottom: top + side_px - 1 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_is_looked_for_in_order_and_the_error_names_every_place() {
        let dir = crate::test_scratch::scratch_dir("model");
        let (a, b) = (dir.path().join("a.dat"), dir.path().join("b.dat"));
        std::fs::write(&b, b"x").unwrap();
        let missing = dir.path().join("missing.dat");
        assert_eq!(locate_model_in(Some(&b), Some(&a), &a).unwrap(), b);
        assert_eq!(locate_model_in(None, Some(&b), &a).unwrap(), b);
        assert_eq!(locate_model_in(None, None, &b).unwrap(), b);
        // A place named but missing is an error, even when a later place has the file.
        let err = locate_model_in(Some(&a), Some(&b), &b).unwrap_err().to_string();
        assert!(err.contains("--model") && err.contains("a.dat (no such file)"), "{err}");
        let err = locate_model_in(None, None, &missing).unwrap_err().to_string();
        assert!(err.contains("YANIMOJI_DLIB_MODEL (not given)") && err.contains("missing.dat"), "{err}");
        assert!(err.contains("libdlib-data"), "{err}");
    }

    #[test]
    fn a_tracking_box_frames_the_points_like_a_detection() {
        let points = std::array::from_fn(|i| {
            Vec2::new(100.0 + (i % 10) as f32 * 20.0, 200.0 + (i / 10) as f32 * 30.0)
        });
        let b = box_around(&Landmarks::new(points).unwrap());
        assert_eq!(b.width(), b.height());
        assert!((b.width() as f32 - 1.12 * 180.0).abs() <= 1.0);
        // Centred on x, raised above the points' centre (the brows are low in dlib's box).
        assert!(((b.left + b.right) as f32 * 0.5 - 189.5).abs() <= 1.0);
        assert!((b.top + b.bottom) as f32 * 0.5 < 290.0 - 0.1 * 180.0);
    }
}
