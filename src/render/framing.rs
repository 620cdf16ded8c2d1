//! Default framing: a front camera (looking along −Z at the subject, who looks along +Z) that
//! fits given world-space bounds into the image: `yanimoji render`'s default camera (on the
//! neutral mesh) and the sheets' tile camera (on the neutral landmark anchors). The face
//! generator's default camera is its own (`face::camera_defaults`).

use glam::Vec3;

use crate::avatar::PosedMesh;
use crate::camera::Camera;

/// Vertical field of view of the default camera, degrees (a portrait lens: little perspective
/// distortion, as a phone held at arm's length gives).
pub const DEFAULT_VERTICAL_FOV_DEG: f32 = 25.0;

/// Fraction of the image the bounds fill in their tighter direction.
pub const DEFAULT_FILL: f32 = 0.85;

/// A camera in front of `(min, max)` (on +Z), looking at its centre along −Z with +Y up, far
/// enough that the box's front face fills [`DEFAULT_FILL`] of the image in its tighter direction.
///
/// Callers should pass bounds that do not change with expression or pose (the neutral mesh, or
/// the neutral landmark anchors), so the camera stays put across frames.
#[must_use]
pub fn front_camera(min: Vec3, max: Vec3, width_px: u32, height_px: u32) -> Camera {
    front_camera_with(min, max, width_px, height_px, DEFAULT_VERTICAL_FOV_DEG, DEFAULT_FILL)
}

/// [`front_camera`] with an explicit field of view and fill fraction.
#[must_use]
pub fn front_camera_with(
    min: Vec3,
    max: Vec3,
    width_px: u32,
    height_px: u32,
    vertical_fov_deg: f32,
    fill: f32,
) -> Camera {
    let centre = 0.5 * (min + max);
    let half = (0.5 * (max - min)).max(Vec3::splat(1e-6));
    let aspect = width_px.max(1) as f32 / height_px.max(1) as f32;
    let tan_half_v = (0.5 * vertical_fov_deg.to_radians()).tan();
    // Distance from the box's front face at which its half-height (half-width) spans `fill` of
    // the half-image vertically (horizontally).
    let fit_v = half.y / (fill * tan_half_v);
    let fit_h = half.x / (fill * tan_half_v * aspect);
    let distance = fit_v.max(fit_h) + half.z;
    let eye = Vec3::new(centre.x, centre.y, centre.z + distance);
    Camera::look_at(eye, centre, Vec3::Y, vertical_fov_deg, width_px, height_px)
}

/// `yanimoji render`'s default camera: [`front_camera_with`] on the bounds of the neutral mesh,
/// [`DEFAULT_FILL`], `vertical_fov_deg` or [`DEFAULT_VERTICAL_FOV_DEG`]. `None` for an empty mesh.
#[must_use]
pub fn avatar_camera(
    neutral: &PosedMesh,
    width_px: u32,
    height_px: u32,
    vertical_fov_deg: Option<f32>,
) -> Option<Camera> {
    let (lo, hi) = neutral.bounds()?;
    let fov = vertical_fov_deg.unwrap_or(DEFAULT_VERTICAL_FOV_DEG);
    Some(front_camera_with(lo, hi, width_px, height_px, fov, DEFAULT_FILL))
}

/// The bounds of some points; `None` when there are none.
#[must_use]
pub fn bounds_of(points: &[Vec3]) -> Option<(Vec3, Vec3)> {
    let first = *points.first()?;
    Some(points.iter().fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_face_fills_the_image_as_asked() {
        let (min, max) = (Vec3::new(-0.1, 1.4, -0.1), Vec3::new(0.1, 1.7, 0.12));
        let cam = front_camera(min, max, 400, 300);
        assert!((cam.vertical_fov_deg() - DEFAULT_VERTICAL_FOV_DEG).abs() < 1e-3);
        let top = cam.project(Vec3::new(0.0, max.y, max.z)).unwrap();
        let bottom = cam.project(Vec3::new(0.0, min.y, max.z)).unwrap();
        let spanned = (bottom.y - top.y) / 300.0;
        assert!((spanned - DEFAULT_FILL).abs() < 1e-3, "spans {spanned}");
        let centre = cam.project(Vec3::new(0.0, 1.55, max.z)).unwrap();
        assert!((centre.x - 200.0).abs() < 1e-2, "{centre}");
        let left = cam.project(Vec3::new(min.x, 1.55, max.z)).unwrap();
        let right = cam.project(Vec3::new(max.x, 1.55, max.z)).unwrap();
        assert!(left.x > 0.0 && right.x < 400.0 && left.x < right.x, "{left} {right}");
        assert!(cam.position().z > max.z);
    }
}
