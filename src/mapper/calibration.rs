//! The neutral reference (seed §2.3, §3.3): the mean measures of the first second of frames, the
//! frame rate from their timestamps, a warning when that lead-in moves, and its JSON file.

use std::collections::BTreeMap;
use std::path::Path;

use crate::input::FileError;

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::features::{measure, Feature, Features, EXTENSION_FEATURES, FEATURE_COUNT};
use super::frontal::TEMPLATE;
use super::profile::RotationParams;
use crate::landmarks::{Landmarks, COUNT};

/// Seed §2.3: the first second after the camera opens is the calibration window.
pub const WINDOW_S: f64 = 1.0;

/// A lead-in landmark whose standard deviation exceeds this fraction of the interocular distance
/// (36–45) gives a warning. 0.05 is about 4–5 px on a 200 px face: detector jitter of ~1 px stays
/// well below it, a blink, a smile or a few degrees of head turn go above.
pub const MOTION_WARNING_IOD: f32 = 0.05;

/// A lead-in whose mean head pose, read by eq. 14–16 against the generic face ([`TEMPLATE`]),
/// turns more than this in yaw or pitch gives a warning (§2.3 wants "a straight-frontal" face).
pub const FRONTAL_WARNING_DEG: f32 = 10.0;

/// Whether a lead-in turned by `yaw_deg` and `pitch_deg` is beyond [`FRONTAL_WARNING_DEG`].
#[must_use]
pub fn beyond_frontal(yaw_deg: f32, pitch_deg: f32) -> bool {
    yaw_deg.abs() > FRONTAL_WARNING_DEG || pitch_deg.abs() > FRONTAL_WARNING_DEG
}

/// The saved neutral face (the seed's `self.someValue`s).
/// # Example
/// See [`Seed`](crate::Seed) for a calibration made from a lead-in; it round-trips through JSON:
/// ```
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// let generator = yanimoji::Generator::from_avatar(&avatar)?;
/// let neutral = generator.generate(&yanimoji::FaceParams::default())?.landmarks;
/// let frames: Vec<_> = (0..30).map(|k| (k as f64 / 30.0, neutral)).collect();
/// let made = yanimoji::Calibration::from_lead_in(frames.iter().map(|(t, l)| (*t, l)))?;
/// assert!(made.warnings.is_empty());
/// assert_eq!(made.calibration.frames, 30);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Frame rate estimated from the lead-in timestamps.
    pub fps: f64,
    /// Number of frames averaged.
    pub frames: usize,
    /// Mean interocular distance 36–45 over the lead-in, pixels.
    pub interocular_px: f32,
    /// Largest per-landmark standard deviation over the lead-in, in interocular distances.
    pub lead_in_motion_iod: f32,
    /// The mean of every measure over the lead-in.
    #[serde(with = "named_features")]
    pub neutral: Features,
    /// The mean position of every landmark over the lead-in, pixels (for pose compensation;
    /// absent from calibration files written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f32; 2]>>,
}

/// A lead-in that is usable but suspicious.
#[derive(Clone, Debug, PartialEq)]
pub enum CalibrationWarning {
    /// A landmark moved more than [`MOTION_WARNING_IOD`] during the lead-in.
    Moving {
        /// The landmark that moved most.
        point: usize,
        /// Its standard deviation in interocular distances.
        std_iod: f32,
    },
    /// The solver reads the lead-in as an expression (see `solve::NOT_NEUTRAL_WEIGHT`).
    NotNeutral {
        /// The strongest shape.
        shape: crate::blendshape::Blendshape,
        /// Its weight.
        weight: f32,
    },
    /// The lead-in's mean pose is not frontal (beyond [`FRONTAL_WARNING_DEG`]).
    NotFrontal {
        /// Mean yaw, degrees.
        yaw_deg: f32,
        /// Mean pitch, degrees.
        pitch_deg: f32,
    },
    /// The solver takes the lead-in as the reference pose, facing the camera
    /// (`SolveSettings::lead_in_faces_camera`), but the points say it is turned (beyond
    /// [`FRONTAL_WARNING_DEG`]).
    TurnedReference {
        /// Estimated yaw, degrees.
        yaw_deg: f32,
        /// Estimated pitch, degrees.
        pitch_deg: f32,
    },
}

impl std::fmt::Display for CalibrationWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Moving { point, std_iod } => write!(
                f,
                "the calibration lead-in is not still: landmark {point} moves with a standard deviation of \
                 {std_iod:.3} interocular distances (warning above {MOTION_WARNING_IOD}); the neutral reference \
                 may be wrong"
            ),
            Self::NotNeutral { shape, weight } => write!(
                f,
                "the calibration lead-in does not look neutral: it reads as {} at {weight:.2} (warning above \
                 {}); the first second is taken as the neutral face, so that expression becomes zero and \
                 everything after is measured from it",
                shape.seed_name(),
                crate::mapper::solve::NOT_NEUTRAL_WEIGHT
            ),
            Self::NotFrontal { yaw_deg, pitch_deg } => write!(
                f,
                "the calibration lead-in does not face the camera: yaw {yaw_deg:.1}°, pitch {pitch_deg:.1}° \
                 against a generic frontal face (warning beyond ±{FRONTAL_WARNING_DEG}°); the seed measures \
                 every expression against this face, so turned faces read as expressions"
            ),
            Self::TurnedReference { yaw_deg, pitch_deg } => write!(
                f,
                "the calibration lead-in looks turned from the camera: yaw {yaw_deg:.1}°, pitch {pitch_deg:.1}° \
                 as the points say (warning beyond ±{FRONTAL_WARNING_DEG}°); it is taken as facing the camera, \
                 the reference pose, so every later pose is measured from it"
            ),
        }
    }
}

/// Smallest mean interocular distance a lead-in may have, in pixels.
pub const MIN_INTEROCULAR_PX: f64 = 1.0;

/// Why no calibration could be made or read.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// Fewer frames than one second.
    #[error("{frames} frame(s) spanning {span_s:.3} s: shorter than the {WINDOW_S} s calibration window")]
    TooShort {
        /// Frames seen.
        frames: usize,
        /// Their time span including one frame interval.
        span_s: f64,
    },
    /// The lead-in's eyes are (nearly) on top of each other: every point at one place, or a
    /// face too small to measure, whose saved calibration could not be read back.
    #[error("the lead-in's mean interocular distance is {interocular_px} px: not a face (all points at one place?)")]
    Degenerate {
        /// The mean distance between the outer eye corners.
        interocular_px: f64,
    },
    /// Timestamps do not increase.
    #[error("timestamp {t} of lead-in frame {index} does not increase")]
    NonIncreasing {
        /// Position in the lead-in.
        index: usize,
        /// The timestamp.
        t: f64,
    },
    /// The file could not be read, or is not a calibration.
    #[error(transparent)]
    File(#[from] FileError),
}

/// A calibration and what was suspicious about its lead-in.
#[derive(Clone, Debug)]
pub struct Calibrated {
    /// The neutral reference.
    pub calibration: Calibration,
    /// Warnings, as data for the caller to print.
    pub warnings: Vec<CalibrationWarning>,
}

impl Calibration {
    /// Calibrates on the frames of the first [`WINDOW_S`] seconds of `frames` (`(t_s, landmarks)`,
    /// in order); later frames are not read.
    ///
    /// # Errors
    /// Non-increasing timestamps, or fewer frames than a full second (the span of the lead-in
    /// frames plus one frame interval must reach 1 s).
    pub fn from_lead_in<'a>(
        frames: impl IntoIterator<Item = (f64, &'a Landmarks)>,
    ) -> Result<Calibrated, CalibrationError> {
        let mut sum = [0.0f64; FEATURE_COUNT];
        let mut point_sum = [Vec2::ZERO.as_dvec2(); COUNT];
        let mut point_sq = [Vec2::ZERO.as_dvec2(); COUNT];
        let mut iod_sum = 0.0f64;
        let (mut n, mut t0, mut t_last) = (0usize, 0.0f64, f64::NEG_INFINITY);
        for (index, (t, lm)) in frames.into_iter().enumerate() {
            if n == 0 {
                t0 = t;
            } else if t.is_nan() || t <= t_last {
                return Err(CalibrationError::NonIncreasing { index, t });
            }
            if t >= t0 + WINDOW_S {
                break;
            }
            t_last = t;
            n += 1;
            let f = measure(lm);
            for (s, v) in sum.iter_mut().zip(f.0) {
                *s += f64::from(v);
            }
            for (i, p) in lm.points().iter().enumerate() {
                let p = p.as_dvec2();
                point_sum[i] += p;
                point_sq[i] += p * p;
            }
            iod_sum += f64::from(lm.interocular_distance());
        }
        let frame_interval = if n > 1 { (t_last - t0) / (n - 1) as f64 } else { 0.0 };
        let span_s = if n > 0 { t_last - t0 + frame_interval } else { 0.0 };
        if n < 2 || span_s < WINDOW_S - 1e-6 {
            return Err(CalibrationError::TooShort { frames: n, span_s });
        }
        let nf = n as f64;
        let mut neutral = Features::ZERO;
        for (v, s) in neutral.0.iter_mut().zip(sum) {
            *v = (s / nf) as f32;
        }
        let interocular = iod_sum / nf;
        // `load` refuses a non-positive distance; refuse here what could not be read back, and
        // any face under a pixel between the eyes.
        if !(interocular.is_finite() && interocular >= MIN_INTEROCULAR_PX) {
            return Err(CalibrationError::Degenerate { interocular_px: interocular });
        }
        let (mut worst, mut worst_std) = (0, 0.0f64);
        for i in 0..COUNT {
            let mean = point_sum[i] / nf;
            let var = (point_sq[i] / nf - mean * mean).max(glam::DVec2::ZERO);
            let std = (var.x + var.y).sqrt();
            if std > worst_std {
                (worst, worst_std) = (i, std);
            }
        }
        let lead_in_motion_iod = (worst_std / interocular.max(1e-9)) as f32;
        let mut warnings = Vec::new();
        if lead_in_motion_iod > MOTION_WARNING_IOD {
            warnings.push(CalibrationWarning::Moving { point: worst, std_iod: lead_in_motion_iod });
        }
        let (yaw_deg, pitch_deg) = absolute_yaw_pitch(&neutral);
        if beyond_frontal(yaw_deg, pitch_deg) {
            warnings.push(CalibrationWarning::NotFrontal { yaw_deg, pitch_deg });
        }
        let calibration = Calibration {
            fps: (n - 1) as f64 / (t_last - t0),
            frames: n,
            interocular_px: interocular as f32,
            lead_in_motion_iod,
            neutral,
            points: Some(point_sum.iter().map(|p| [(p.x / nf) as f32, (p.y / nf) as f32]).collect()),
        };
        Ok(Calibrated { calibration, warnings })
    }

    /// The JSON text.
    #[must_use]
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).expect("a calibration always serialises") + "\n"
    }

    /// Reads a calibration file.
    ///
    /// # Errors
    /// The file cannot be read, is not a calibration, or holds non-finite or missing values.
    pub fn load(path: &Path) -> Result<Self, CalibrationError> {
        let text = crate::input::read_text(path, crate::input::Cap::Text)
            .map_err(|source| FileError::Io { path: path.to_path_buf(), source })?;
        let invalid = |problem: String| {
            CalibrationError::from(FileError::Invalid { path: path.to_path_buf(), problem })
        };
        let value = crate::input::json::parse(&text).map_err(|e| invalid(e.to_string()))?;
        if value.get("format").and_then(serde_json::Value::as_str) == Some(super::solve::FORMAT) {
            return Err(invalid(
                "a solver calibration (saved by --mapper solve); --mapper seed needs one saved by \
                 `map --mapper seed --save-calibration`"
                    .into(),
            ));
        }
        let mut calibration: Self = serde_json::from_value(value).map_err(|e| invalid(e.to_string()))?;
        if !(calibration.fps > 0.0 && calibration.fps.is_finite() && calibration.interocular_px > 0.0) {
            return Err(invalid("fps and interocular_px must be positive".into()));
        }
        if let Some(points) = &calibration.points {
            if points.len() != COUNT || points.iter().flatten().any(|v| !v.is_finite()) {
                return Err(invalid(format!("points must be {COUNT} finite [x, y] pairs")));
            }
        }
        if let Some(k) = Feature::ALL.iter().find(|&&k| calibration.neutral[k].is_nan()) {
            // Saved before our extension measures: read them off the mean neutral points.
            let points = calibration.points.as_ref().ok_or_else(|| {
                invalid(format!(
                    "measure `{}` is missing (and there are no points to measure it on)",
                    k.name()
                ))
            })?;
            let points: [Vec2; COUNT] = std::array::from_fn(|i| Vec2::new(points[i][0], points[i][1]));
            let measured = measure(&Landmarks::new(points).map_err(|e| invalid(e.to_string()))?);
            for k in EXTENSION_FEATURES {
                if calibration.neutral[k].is_nan() {
                    calibration.neutral[k] = measured[k];
                }
            }
        }
        Ok(calibration)
    }
}

/// Eq. 14 and eq. 16 of `f` against the generic face's frontal values instead of a calibration
/// (which is frontal by definition), through the default gains: (yaw, pitch) in degrees.
#[must_use]
pub fn absolute_yaw_pitch(f: &Features) -> (f32, f32) {
    let points: [Vec2; COUNT] = std::array::from_fn(|i| Vec2::new(TEMPLATE[i][0], TEMPLATE[i][1]) * 100.0);
    let frontal = measure(&Landmarks::new(points).expect("finite"));
    let gains = RotationParams::default();
    let yaw =
        (gains.yaw_gain * (f[Feature::HorizontalRotation] - frontal[Feature::HorizontalRotation])).atan();
    let pitch =
        (gains.pitch_gain * (f[Feature::VerticalRotation] / frontal[Feature::VerticalRotation] - 1.0)).atan();
    (yaw.to_degrees(), pitch.to_degrees())
}

/// `Features` as a JSON object of measure names, in storage order; all must be present and finite.
mod named_features {
    use super::*;

    pub fn serialize<S: serde::Serializer>(f: &Features, s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(Feature::ALL.iter().map(|&k| (k.name(), f[k])))
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Features, D::Error> {
        use serde::de::Error;
        let map = BTreeMap::<String, f32>::deserialize(d)?;
        let mut out = Features::ZERO;
        for (name, value) in &map {
            let k = Feature::from_name(name)
                .ok_or_else(|| D::Error::custom(format!("unknown measure `{name}`")))?;
            if !value.is_finite() {
                return Err(D::Error::custom(format!("measure `{name}` is not finite")));
            }
            out[k] = *value;
        }
        // Our extensions' measures may be missing from older files: NaN here, filled from the
        // neutral points by `Calibration::load`.
        for k in Feature::ALL.iter().filter(|k| !map.contains_key(k.name())) {
            if !EXTENSION_FEATURES.contains(k) {
                return Err(D::Error::custom(format!("measure `{}` is missing", k.name())));
            }
            out[*k] = f32::NAN;
        }
        Ok(out)
    }
}
