//! What the solver estimates: a head pose about the pivot and one value per basis column.

use glam::{DQuat, DVec3, EulerRot};

use super::basis::LinearBasis;
use crate::pose::HeadPose;

/// A pose and the basis variables.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Head rotation about the pivot.
    pub rotation: DQuat,
    /// Translation after the rotation, metres.
    pub translation: DVec3,
    /// One value per basis column.
    pub x: Vec<f64>,
}

impl Estimate {
    /// Frontal, centred, all variables at their priors clamped to their bounds.
    #[must_use]
    pub fn initial(basis: &LinearBasis) -> Self {
        Self {
            rotation: DQuat::IDENTITY,
            translation: DVec3::ZERO,
            x: basis.columns.iter().map(|c| c.prior.clamp(c.lo, c.hi)).collect(),
        }
    }
}

/// `R` and `t` as a head pose.
pub(super) fn to_head_pose(rotation: DQuat, translation: DVec3) -> HeadPose {
    let (yaw, pitch, roll) = rotation.to_euler(EulerRot::YXZ);
    HeadPose {
        yaw: yaw.to_degrees() as f32,
        pitch: pitch.to_degrees() as f32,
        roll: roll.to_degrees() as f32,
        translation: translation.as_vec3(),
    }
}
