//! The one pinhole camera shared by the face generator (projection) and the ray tracer (rays).
//!
//! Camera space is right-handed: +X right, +Y up, the camera looks down −Z (glTF's convention).
//! Image space is pixels with the origin at the top-left corner of the image, x right, y down;
//! pixel (i, j) covers [i, i+1) × [j, j+1), so its centre is (i + 0.5, j + 0.5).

mod record;

pub use record::CameraRecord;

use glam::{Affine3A, Mat3A, Vec2, Vec3, Vec3A};

/// A pinhole camera: intrinsics in pixels and a rigid pose in world space.
/// # Example
/// ```
/// use glam::Vec3;
/// let camera = yanimoji::Camera::look_at(Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO, Vec3::Y, 40.0, 640, 480);
/// let centre = camera.project(Vec3::ZERO).expect("in front of the camera");
/// assert!((centre - glam::Vec2::new(320.0, 240.0)).length() < 1e-3);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Image width in pixels.
    pub width_px: u32,
    /// Image height in pixels.
    pub height_px: u32,
    /// Focal length in pixels (the same for x and y: square pixels).
    pub focal_px: f32,
    /// Principal point in pixels (image space, y down).
    pub principal_px: Vec2,
    /// Camera-to-world rigid transform (the camera looks down its local −Z).
    pub world_from_camera: Affine3A,
}

impl Camera {
    /// A camera at `eye` looking at `target`, `up` roughly up, with vertical field of view
    /// `vertical_fov_deg` and the principal point at the image centre.
    #[must_use]
    pub fn look_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        vertical_fov_deg: f32,
        width_px: u32,
        height_px: u32,
    ) -> Self {
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
        let true_up = right.cross(forward);
        let rotation = Mat3A::from_cols(right.into(), true_up.into(), (-forward).into());
        let focal_px = 0.5 * height_px as f32 / (0.5 * vertical_fov_deg.to_radians()).tan();
        Self {
            width_px,
            height_px,
            focal_px,
            principal_px: Vec2::new(width_px as f32, height_px as f32) * 0.5,
            world_from_camera: Affine3A::from_mat3_translation(rotation.into(), eye),
        }
    }

    /// A camera from intrinsics (focal length and principal point in pixels) and a rigid pose
    /// (rotation and translation: the projection and the solver assume no scale).
    #[must_use]
    pub fn from_intrinsics(
        focal_px: f32,
        principal_px: Vec2,
        width_px: u32,
        height_px: u32,
        world_from_camera: Affine3A,
    ) -> Self {
        Self { width_px, height_px, focal_px, principal_px, world_from_camera }
    }

    /// A camera with rigid pose `world_from_camera` (looking down its local −Z, as glTF cameras do),
    /// vertical field of view `vertical_fov_deg` and the principal point at the image centre.
    #[must_use]
    pub fn from_vertical_fov(
        world_from_camera: Affine3A,
        vertical_fov_deg: f32,
        width_px: u32,
        height_px: u32,
    ) -> Self {
        let focal_px = 0.5 * height_px as f32 / (0.5 * vertical_fov_deg.to_radians()).tan();
        let principal_px = Vec2::new(width_px as f32, height_px as f32) * 0.5;
        Self { width_px, height_px, focal_px, principal_px, world_from_camera }
    }

    /// The vertical field of view in degrees (exact when the principal point is centred).
    #[must_use]
    pub fn vertical_fov_deg(&self) -> f32 {
        (2.0 * (0.5 * self.height_px as f32 / self.focal_px).atan()).to_degrees()
    }

    /// The camera's position in world space.
    #[must_use]
    pub fn position(&self) -> Vec3 {
        self.world_from_camera.translation.into()
    }

    /// The same camera with a different image size, keeping the field of view and centring the
    /// principal point proportionally.
    #[must_use]
    pub fn with_size(&self, width_px: u32, height_px: u32) -> Self {
        let scale = height_px as f32 / self.height_px as f32;
        Self {
            width_px,
            height_px,
            focal_px: self.focal_px * scale,
            principal_px: Vec2::new(
                self.principal_px.x / self.width_px as f32 * width_px as f32,
                self.principal_px.y * scale,
            ),
            world_from_camera: self.world_from_camera,
        }
    }

    /// Projects a world-space point to image pixels (y down); `None` when it is not in front of
    /// the camera.
    #[must_use]
    pub fn project(&self, world: Vec3) -> Option<Vec2> {
        let p = self.world_from_camera.inverse().transform_point3a(Vec3A::from(world));
        (p.z < 0.0).then(|| self.project_camera_space(p))
    }

    /// Projects many points with one matrix inversion; points behind the camera give NaN.
    pub fn project_all<'a>(
        &'a self,
        world: impl IntoIterator<Item = Vec3> + 'a,
    ) -> impl Iterator<Item = Vec2> + 'a {
        let camera_from_world = self.world_from_camera.inverse();
        world.into_iter().map(move |w| {
            let p = camera_from_world.transform_point3a(Vec3A::from(w));
            if p.z < 0.0 {
                self.project_camera_space(p)
            } else {
                Vec2::NAN
            }
        })
    }

    fn project_camera_space(&self, p: Vec3A) -> Vec2 {
        let inv_depth = -1.0 / p.z;
        Vec2::new(
            self.principal_px.x + self.focal_px * p.x * inv_depth,
            self.principal_px.y - self.focal_px * p.y * inv_depth,
        )
    }

    /// The world-space ray through image position `pixel` (continuous coordinates, y down):
    /// origin at the camera centre and a unit direction.
    #[must_use]
    pub fn ray_through(&self, pixel: Vec2) -> (Vec3A, Vec3A) {
        let d = Vec3A::new(
            (pixel.x - self.principal_px.x) / self.focal_px,
            -(pixel.y - self.principal_px.y) / self.focal_px,
            -1.0,
        );
        let direction = self.world_from_camera.transform_vector3a(d).normalize();
        (self.world_from_camera.translation, direction)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_puts_the_target_at_the_principal_point() {
        let cam = Camera::look_at(Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO, Vec3::Y, 30.0, 640, 480);
        let p = cam.project(Vec3::ZERO).unwrap();
        assert!((p - Vec2::new(320.0, 240.0)).length() < 1e-4, "{p}");
        assert!((cam.vertical_fov_deg() - 30.0).abs() < 1e-4);
        // +X world is image right, +Y world is image up (smaller y).
        let right = cam.project(Vec3::new(0.1, 0.0, 0.0)).unwrap();
        let up = cam.project(Vec3::new(0.0, 0.1, 0.0)).unwrap();
        assert!(right.x > 320.0 && (right.y - 240.0).abs() < 1e-3);
        assert!(up.y < 240.0 && (up.x - 320.0).abs() < 1e-3);
        assert_eq!(cam.project(Vec3::new(0.0, 0.0, 2.0)), None);
    }

    #[test]
    fn rays_and_projection_are_inverse() {
        let cam =
            Camera::look_at(Vec3::new(0.3, 0.2, 0.9), Vec3::new(0.0, 0.1, 0.0), Vec3::Y, 25.0, 320, 200);
        for &(x, y) in &[(0.5, 0.5), (100.25, 50.0), (319.5, 199.5)] {
            let (o, d) = cam.ray_through(Vec2::new(x, y));
            let back = cam.project((o + d * 0.7).into()).unwrap();
            assert!((back - Vec2::new(x, y)).length() < 1e-3, "{back} vs {x},{y}");
            assert!((d.length() - 1.0).abs() < 1e-6);
        }
        let all: Vec<Vec2> = cam.project_all([Vec3::new(0.0, 0.1, 0.0)]).collect();
        assert!((all[0] - cam.principal_px).length() < 1e-3);
    }

    #[test]
    fn resizing_keeps_the_field_of_view() {
        let cam = Camera::look_at(Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO, Vec3::Y, 30.0, 640, 480);
        let small = cam.with_size(320, 240);
        assert!((small.vertical_fov_deg() - 30.0).abs() < 1e-4);
        let p = small.project(Vec3::new(0.05, 0.02, 0.0)).unwrap();
        let q = cam.project(Vec3::new(0.05, 0.02, 0.0)).unwrap();
        assert!((p * 2.0 - q).length() < 1e-3);
    }
}
