//! Head pose: yaw, pitch and roll in degrees plus a translation, and the rotation they make.
//!
//! The head's frame is the avatar's model space: +X towards the subject's left, +Y up, +Z out of
//! the face (the subject looks along +Z). Angles are right-handed rotations, applied as
//! `R = Ry(yaw) · Rx(pitch) · Rz(roll)` about the head pivot:
//! - **yaw > 0** turns the face towards the subject's left: an unmirrored camera in front sees the
//!   nose tip move to image-right;
//! - **pitch > 0** tips the face down (the nose moves to image-down);
//! - **roll > 0** tilts the head towards the subject's right shoulder: counter-clockwise in the
//!   image.

use glam::{Affine3A, EulerRot, Quat, Vec3};
use serde::{Deserialize, Serialize};

/// A rigid head pose.
/// # Example
/// ```
/// let pose = yanimoji::HeadPose::from_degrees(20.0, 0.0, 0.0);
/// // A yaw turns the head about +Y: the nose (+Z) swings towards +X, the subject's left.
/// let nose = pose.rotation() * glam::Vec3::Z;
/// assert!(nose.x > 0.3);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HeadPose {
    /// Rotation about +Y in degrees; positive turns the face to the subject's left.
    pub yaw: f32,
    /// Rotation about +X in degrees; positive tips the face down.
    pub pitch: f32,
    /// Rotation about +Z in degrees; positive tilts towards the subject's right shoulder.
    pub roll: f32,
    /// Translation in metres, applied after the rotation.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub translation: Vec3,
}

fn is_zero(v: &Vec3) -> bool {
    *v == Vec3::ZERO
}

impl HeadPose {
    /// The frontal pose.
    pub const FRONTAL: HeadPose = HeadPose { yaw: 0.0, pitch: 0.0, roll: 0.0, translation: Vec3::ZERO };

    /// A pose from the three angles in degrees, no translation.
    #[must_use]
    pub const fn from_degrees(yaw: f32, pitch: f32, roll: f32) -> Self {
        Self { yaw, pitch, roll, translation: Vec3::ZERO }
    }

    /// The rotation `Ry(yaw) · Rx(pitch) · Rz(roll)`.
    #[must_use]
    pub fn rotation(&self) -> Quat {
        Quat::from_euler(
            EulerRot::YXZ,
            self.yaw.to_radians(),
            self.pitch.to_radians(),
            self.roll.to_radians(),
        )
    }

    /// The rigid transform rotating about `pivot` (the head's centre of rotation in model space),
    /// then translating.
    #[must_use]
    pub fn transform_about(&self, pivot: Vec3) -> Affine3A {
        Affine3A::from_translation(pivot + self.translation)
            * Affine3A::from_quat(self.rotation())
            * Affine3A::from_translation(-pivot)
    }

    /// The angle (radians) of the rotation taking this pose's rotation to `other`'s, from the
    /// quaternion difference's vector part: glam's f32 `angle_between` goes through `acos` and
    /// cannot resolve angles under 7e-4 rad.
    #[cfg(test)]
    pub(crate) fn rotation_gap_rad(&self, other: &HeadPose) -> f32 {
        2.0 * (self.rotation().inverse() * other.rotation()).xyz().length()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_conventions() {
        let nose = Vec3::Z;
        let yawed = HeadPose::from_degrees(30.0, 0.0, 0.0).rotation() * nose;
        assert!(yawed.x > 0.4, "positive yaw turns the nose to +X, the subject's left: {yawed}");
        let pitched = HeadPose::from_degrees(0.0, 30.0, 0.0).rotation() * nose;
        assert!(pitched.y < -0.4, "positive pitch tips the nose down: {pitched}");
        let top = Vec3::Y;
        let rolled = HeadPose::from_degrees(0.0, 0.0, 30.0).rotation() * top;
        assert!(rolled.x < -0.4, "positive roll tilts the crown to −X, the subject's right: {rolled}");
    }

    #[test]
    fn transform_about_keeps_the_pivot_fixed() {
        let pivot = Vec3::new(0.0, 1.6, -0.05);
        let t = HeadPose::from_degrees(20.0, -10.0, 5.0).transform_about(pivot);
        assert!((t.transform_point3(pivot) - pivot).length() < 1e-6);
    }
}
