//! The default camera both the generator and the mapper assume: 640×480, focal length 640 px
//! (about a webcam's 53° horizontal field of view; `docs/faces.md` §5 uses focal ≈ image width),
//! straight in front of the face, at the distance that makes the neutral face's jaw width
//! (points 0–16) 200 px wide.

use glam::{Affine3A, Vec2, Vec3};

use crate::camera::Camera;

/// Default image width in pixels.
pub const WIDTH_PX: u32 = 640;
/// Default image height in pixels.
pub const HEIGHT_PX: u32 = 480;
/// Default focal length in pixels.
pub const FOCAL_PX: f32 = 640.0;
/// Width of the neutral face's jaw line 0–16 in the default image.
pub const FACE_WIDTH_PX: f32 = 200.0;

/// A camera on the +Z side of the face looking down −Z at the anchors' centroid, with no rotation
/// (so +X is image-right and +Y image-up), at the distance where jaw points 0 and 16 project
/// [`FACE_WIDTH_PX`] apart.
#[must_use]
pub fn default_camera(neutral_anchors: &[Vec3; 68]) -> Camera {
    let centroid = neutral_anchors.iter().copied().sum::<Vec3>() / 68.0;
    let (left, right) = (neutral_anchors[0], neutral_anchors[16]);
    let jaw_width_m = (right.x - left.x).abs().max(1e-3);
    // Both jaw ends sit at about the same depth; put them at depth f·W/200 from the camera.
    let jaw_depth_m = FOCAL_PX * jaw_width_m / FACE_WIDTH_PX;
    let eye = Vec3::new(centroid.x, centroid.y, 0.5 * (left.z + right.z) + jaw_depth_m);
    Camera::from_intrinsics(
        FOCAL_PX,
        Vec2::new(WIDTH_PX as f32, HEIGHT_PX as f32) * 0.5,
        WIDTH_PX,
        HEIGHT_PX,
        Affine3A::from_translation(eye),
    )
}
