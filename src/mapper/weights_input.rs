//! Weight sequences as the mapper writes them (`map`'s JSON Lines) or as `synth` writes its truth:
//! one frame a line with `t`, `weights` or `truth`, `pose`, and `synth`'s `identity` and `camera`,
//! every value checked and every problem located by `file:line`. `render --sequence` and
//! `animate` read them here.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::blendshape::{MorphWeights, Weights};
use crate::camera::CameraRecord;
use crate::input::{read_text, Cap};
use crate::landmark_model::Identity;
use crate::pose::HeadPose;

/// Largest identity parameter a line may give (the generator draws within ±2σ ≤ ±0.2).
pub const MAX_IDENTITY: f32 = 0.5;

/// Largest head angle a line may give, degrees.
pub const MAX_ANGLE_DEG: f32 = 360.0;

/// One line of a weights sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightsFrame {
    /// The line number in the file (from 1).
    pub line: usize,
    /// The line's `t` in seconds, when given.
    pub t_s: Option<f64>,
    /// `weights` (map's output) or else `truth` (synth's), when either is given; each in [0, 1].
    pub weights: Option<Weights>,
    /// The head pose (frontal when not given): angles finite within ±[`MAX_ANGLE_DEG`].
    pub pose: HeadPose,
    /// The face shape (neutral when not given).
    pub identity: Identity,
    /// The camera `synth` projected with, when given (checked by [`CameraRecord::to_camera`]).
    pub camera: Option<CameraRecord>,
}

/// Why a weights sequence cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum WeightsInputError {
    /// The file cannot be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A line is malformed or holds a value out of range.
    #[error("{}:{line}: {problem}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// The line number (from 1).
        line: usize,
        /// What is wrong.
        problem: String,
    },
    /// No line holds a frame.
    #[error("{}: no frames", .0.display())]
    Empty(PathBuf),
}

#[derive(Deserialize)]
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

/// Reads every non-blank line of `path`.
///
/// # Errors
/// An unreadable file, a bad line, or no frames.
///
/// # Example
/// ```
/// let path = std::env::temp_dir().join(format!("weights-input-doc-{}.jsonl", std::process::id()));
/// std::fs::write(&path, "{\"t\":0,\"weights\":{\"JawOpen\":0.5}}\n{\"t\":0.1,\"pose\":{\"yaw\":10,\"pitch\":0,\"roll\":0}}\n")?;
/// let frames = yanimoji::mapper::weights_input::read(&path)?;
/// assert_eq!(frames[0].weights.unwrap()[yanimoji::Blendshape::JawOpen], 0.5);
/// assert_eq!((frames[1].weights, frames[1].pose.yaw), (None, 10.0));
/// std::fs::remove_file(&path)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read(path: &Path) -> Result<Vec<WeightsFrame>, WeightsInputError> {
    let text = read_text(path, Cap::Text)
        .map_err(|source| WeightsInputError::Read { path: path.to_owned(), source })?;
    let frames = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, line)| {
            let located = |problem| WeightsInputError::Line { path: path.to_owned(), line: i + 1, problem };
            parse_line(line).map(|frame| WeightsFrame { line: i + 1, ..frame }).map_err(located)
        })
        .collect::<Result<Vec<_>, _>>()?;
    if frames.is_empty() {
        return Err(WeightsInputError::Empty(path.to_owned()));
    }
    Ok(frames)
}

/// One line parsed and checked; the error says what is wrong, not where (`line` is 0: [`read`]
/// sets it). The fuzz targets call it directly.
pub(crate) fn parse_line(text: &str) -> Result<WeightsFrame, String> {
    let value = crate::input::json::parse(text).map_err(|e| e.to_string())?;
    let parsed: Line = serde_json::from_value(value).map_err(|e| e.to_string())?;
    if parsed.weights.is_none() && parsed.truth.is_none() && parsed.pose.is_none() {
        return Err("the line has no `weights`, `truth` or `pose`".into());
    }
    let weights = match parsed.weights.as_ref().or(parsed.truth.as_ref()) {
        Some(value) => {
            let weights = Weights::from_json_value(value).map_err(|e| e.to_string())?;
            MorphWeights::from(weights).check_unit_range().map_err(|e| e.to_string())?;
            Some(weights)
        }
        None => None,
    };
    let pose = parsed.pose.unwrap_or_default();
    if ![pose.yaw, pose.pitch, pose.roll].iter().all(|a| a.is_finite() && a.abs() <= MAX_ANGLE_DEG)
        || !pose.translation.is_finite()
    {
        return Err(format!(
            "pose: angles must be finite degrees within ±{MAX_ANGLE_DEG}, the translation finite"
        ));
    }
    let identity = parsed.identity.unwrap_or_default();
    if !identity.to_array().iter().all(|v| v.is_finite() && v.abs() <= MAX_IDENTITY) {
        return Err(format!("identity: every parameter must be a number within ±{MAX_IDENTITY}"));
    }
    if let Some(camera) = &parsed.camera {
        camera.to_camera(glam::Affine3A::IDENTITY)?;
    }
    Ok(WeightsFrame { line: 0, t_s: parsed.t, weights, pose, identity, camera: parsed.camera })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(text: &str) -> Result<Vec<WeightsFrame>, WeightsInputError> {
        // Removed when `file` is dropped, whatever `read` does.
        let file =
            tempfile::Builder::new().prefix("yanimoji-weights-input-").suffix(".jsonl").tempfile().unwrap();
        std::fs::write(file.path(), text).unwrap();
        read(file.path())
    }

    #[test]
    fn bad_lines_are_located_and_explained() {
        for (text, expected) in [
            ("{\"t\":0}\n", ":1: the line has no `weights`"),
            ("\n{\"weights\":{\"JawOpen\":1.5}}\n", ":2: "),
            ("{\"weights\":{\"Nope\":1}}\n", ":1: "),
            ("{\"pose\":{\"yaw\":400,\"pitch\":0,\"roll\":0}}\n", ":1: pose: angles"),
            ("{\"truth\":{},\"identity\":{\"face_width\":0.9}}\n", ":1: identity"),
            ("not json\n", ":1: "),
        ] {
            let message = lines(text).unwrap_err().to_string();
            assert!(message.contains(expected), "{text:?}: {message}");
        }
        assert!(matches!(lines("\n \n"), Err(WeightsInputError::Empty(_))));
    }

    #[test]
    fn truth_stands_in_for_weights_and_defaults_fill_the_rest() {
        let frames = lines("{\"t\":0.5,\"truth\":{\"JawOpen\":0.25}}\n").unwrap();
        assert_eq!(frames[0].t_s, Some(0.5));
        assert_eq!(frames[0].weights.unwrap()[crate::Blendshape::JawOpen], 0.25);
        assert_eq!(
            (frames[0].pose, frames[0].identity, frames[0].camera),
            (HeadPose::FRONTAL, Identity::NEUTRAL, None)
        );
    }
}
