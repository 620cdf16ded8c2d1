//! One line of a `render --sequence` file (JSON: `t`, `weights`/`truth`, `pose`, `identity`,
//! `camera`) parsed into checked values, so the command and the fuzz targets share one reader.

use crate::avatar::MorphWeights;
use crate::face::record::CameraRecord;
use crate::face::Identity;
use crate::{HeadPose, Weights};

/// Largest identity parameter a sequence may give (the generator draws within ±2σ ≤ ±0.2).
pub const MAX_IDENTITY: f32 = 0.5;

/// One line as written.
#[derive(serde::Deserialize)]
struct Line {
    #[serde(default)]
    t: Option<f64>,
    #[serde(default)]
    weights: Option<serde_json::Value>,
    #[serde(default)]
    truth: Option<serde_json::Value>,
    #[serde(default)]
    pose: Option<HeadPose>,
    #[serde(default)]
    identity: Option<Identity>,
    #[serde(default)]
    camera: Option<CameraRecord>,
}

/// One frame of a sequence: what to morph, how to pose and warp it, and (for `synth` output) the
/// camera its landmarks were projected with.
pub struct SequenceFrame {
    /// The line's `t` in seconds, when given and finite.
    pub t_s: Option<f64>,
    /// The morph weights, each in [0, 1].
    pub weights: MorphWeights,
    /// The head pose: angles finite and within ±180°, the translation finite.
    pub pose: HeadPose,
    /// The identity warp, every parameter within ±[`MAX_IDENTITY`].
    pub identity: Identity,
    /// The camera, when the line gives one (checked to build).
    pub camera: Option<CameraRecord>,
}

/// Parses and checks one non-empty line. The error says what is wrong, not where: callers add
/// the file and line number.
///
/// # Errors
/// Not JSON of this shape, no `weights`, `truth` or `pose`, a weight outside [0, 1], an angle
/// outside ±180°, an identity parameter outside ±[`MAX_IDENTITY`], or a camera that cannot be
/// built.
pub fn parse_line(line: &str) -> Result<SequenceFrame, String> {
    let line: Line = serde_json::from_str(line).map_err(|e| e.to_string())?;
    if line.weights.is_none() && line.truth.is_none() && line.pose.is_none() {
        return Err("the line has no `weights`, `truth` or `pose`".into());
    }
    let weights = match line.weights.as_ref().or(line.truth.as_ref()) {
        Some(value) => Weights::from_json_value(value).map_err(|e| e.to_string())?,
        None => Weights::NEUTRAL,
    };
    if let Some((b, v)) = weights.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
        return Err(format!("{b}={v} is outside [0, 1]"));
    }
    let pose = line.pose.unwrap_or_default();
    if !([pose.yaw, pose.pitch, pose.roll].iter().all(|a| a.is_finite() && a.abs() <= 180.0)
        && pose.translation.is_finite())
    {
        return Err("pose: angles must be finite and within ±180°, the translation finite".into());
    }
    let identity = line.identity.unwrap_or_default();
    if !identity.to_array().iter().all(|v| v.is_finite() && v.abs() <= MAX_IDENTITY) {
        return Err(format!("identity: every parameter must be a number within ±{MAX_IDENTITY}"));
    }
    if let Some(camera) = &line.camera {
        camera.to_camera(glam::Affine3A::IDENTITY)?;
    }
    let t_s = line.t.filter(|t| t.is_finite());
    Ok(SequenceFrame { t_s, weights: MorphWeights::from(weights), pose, identity, camera: line.camera })
}
