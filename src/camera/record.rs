//! A camera as a JSON record (`synth`'s `camera` field): intrinsics and the camera-to-world pose,
//! checked when read back.

use glam::{Affine3A, Mat3A, Vec2, Vec3A};
use serde::{Deserialize, Serialize};

use super::Camera;

/// A frame's `camera`: intrinsics and the camera-to-world pose as three rows of a 3×4 matrix
/// (rotation | translation). Files written before the pose was recorded lack `world_from_camera`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraRecord {
    /// Image width in pixels.
    pub width_px: u32,
    /// Image height in pixels.
    pub height_px: u32,
    /// Focal length in pixels.
    pub focal_px: f32,
    /// Principal point in pixels.
    pub principal_px: [f32; 2],
    /// Rows of the camera-to-world matrix `[R | t]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world_from_camera: Option<[[f32; 4]; 3]>,
}

/// Largest image edge a camera record may give.
const MAX_EDGE_PX: u32 = 16_384;

impl CameraRecord {
    /// The record of `camera`.
    #[must_use]
    pub fn from_camera(camera: &Camera) -> Self {
        let m = camera.world_from_camera.matrix3;
        let t = camera.world_from_camera.translation;
        let row = |i: usize| [m.x_axis[i], m.y_axis[i], m.z_axis[i], t[i]];
        Self {
            width_px: camera.width_px,
            height_px: camera.height_px,
            focal_px: camera.focal_px,
            principal_px: camera.principal_px.to_array(),
            world_from_camera: Some([row(0), row(1), row(2)]),
        }
    }

    /// The camera, checked: image edges 1–16384 px, a positive finite focal length, a finite
    /// principal point and a rigid pose (rotation orthonormal within 1e-3, no mirror). A record
    /// without a pose gets `default_pose`.
    ///
    /// # Errors
    /// What is wrong with the record.
    pub fn to_camera(&self, default_pose: Affine3A) -> Result<Camera, String> {
        let (w, h) = (self.width_px, self.height_px);
        if w == 0 || h == 0 || w > MAX_EDGE_PX || h > MAX_EDGE_PX {
            return Err(format!("camera image size {w}x{h}: each edge must be 1 to {MAX_EDGE_PX} pixels"));
        }
        if !(self.focal_px.is_finite() && self.focal_px > 0.0) {
            return Err(format!("camera focal_px {}: must be a positive number", self.focal_px));
        }
        if !self.principal_px.iter().all(|v| v.is_finite()) {
            return Err("camera principal_px: must be finite".to_owned());
        }
        let pose = match self.world_from_camera {
            None => default_pose,
            Some(rows) => {
                if !rows.iter().flatten().all(|v| v.is_finite()) {
                    return Err("camera world_from_camera: must be finite".to_owned());
                }
                let col = |j: usize| Vec3A::new(rows[0][j], rows[1][j], rows[2][j]);
                let rotation = Mat3A::from_cols(col(0), col(1), col(2));
                let off_identity = (rotation.transpose() * rotation - Mat3A::IDENTITY).to_cols_array();
                if off_identity.iter().any(|v| v.abs() > 1e-3) || rotation.determinant() <= 0.0 {
                    return Err("camera world_from_camera: the rotation is not a rigid rotation".to_owned());
                }
                Affine3A { matrix3: rotation, translation: col(3) }
            }
        };
        Ok(Camera::from_intrinsics(self.focal_px, Vec2::from_array(self.principal_px), w, h, pose))
    }
}
