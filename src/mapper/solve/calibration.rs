//! What Solve's calibration found on the neutral lead-in: identity, lead-in pose and per-landmark
//! neutral offsets, all a later run needs to map single frames as the calibrating run does.

use glam::{DQuat, DVec3};

use super::estimate::to_head_pose;
use crate::blendshape::Blendshape;
use crate::landmark_model::Identity;
use crate::pose::HeadPose;

/// A lead-in whose mean frame, fitted before the neutral offsets exist, reads a weight above this
/// on some shape is probably not neutral (a smile held through the first second): the offsets
/// would make that expression the new zero, so the caller warns. See [`SolveCalibration::expression`].
pub const NOT_NEUTRAL_WEIGHT: f64 = 0.35;

/// What calibration found: all a later run needs to map single frames as this run does.
/// # Example
/// ```
/// use yanimoji::{FaceParams, Generator, Identity, Solve, SolveSettings};
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// let generator = Generator::from_avatar(&avatar)?;
/// let face = FaceParams { identity: Identity::random(3, 0), ..FaceParams::default() };
/// let lead_in = vec![generator.generate(&face)?.landmarks; 10];
/// let mut solve = Solve::from_avatar(&avatar, generator.camera(), SolveSettings::default())?;
/// let calibration = solve.calibrate(&lead_in);
/// assert!(calibration.rms_residual_px < 1.0 && calibration.not_neutral().is_none());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct SolveCalibration {
    /// The estimated face shape.
    pub identity: Identity,
    /// The lead-in's head rotation (world axes), where a cold frame's search starts.
    pub rotation: DQuat,
    /// The lead-in's head translation, metres.
    pub translation: DVec3,
    /// Per landmark, the neutral offset in the head's frame (model space, metres): where this face
    /// at rest puts the point, less where the identity-warped avatar anchor is. It lies in the
    /// image plane of the lead-in (depth is not observable from one view).
    pub neutral_offsets_m: [DVec3; 68],
    /// Root-mean-square reprojection residual of the identity fit before the offsets, pixels.
    pub rms_residual_px: f64,
    /// Frames averaged.
    pub frames: usize,
    /// The strongest weight the lead-in's mean frame reads before the offsets, and its shape.
    pub expression: Option<(Blendshape, f64)>,
}

impl SolveCalibration {
    /// The lead-in's head pose (degrees, README conventions).
    #[must_use]
    pub fn pose(&self) -> HeadPose {
        to_head_pose(self.rotation, self.translation)
    }

    /// The shape and weight when the lead-in reads as an expression ([`NOT_NEUTRAL_WEIGHT`]).
    #[must_use]
    pub fn not_neutral(&self) -> Option<(Blendshape, f64)> {
        self.expression.filter(|&(_, w)| w > NOT_NEUTRAL_WEIGHT)
    }
}
