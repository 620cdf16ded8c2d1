//! The camera in double precision for the solver: projection of an estimate's anchors and the
//! pinhole's sparse derivative.

use glam::{DMat3, DVec2, DVec3};

use super::basis::LinearBasis;
use super::estimate::Estimate;
use crate::camera::Camera;

/// The camera in double precision.
#[derive(Clone, Copy, Debug)]
pub struct Projector {
    camera_from_world: DMat3,
    /// Turns a step solved in camera axes into world axes.
    world_from_camera: DMat3,
    camera_offset: DVec3,
    focal_px: f64,
    principal_px: DVec2,
}

/// An estimate's pose seen from the camera: anchor `a` sits at
/// `camera_from_model · (a − pivot) + origin` in camera space.
pub(super) struct View {
    pub camera_from_model: DMat3,
    pub origin: DVec3,
}

/// The derivative of a projected point wrt its camera-space position. A pinhole's `u` moves only
/// with `c.x` and `c.z`, and `v` only with `c.y` and `c.z`: `∂u/∂c = (across, 0, du_dz)` and
/// `∂v/∂c = (0, −across, dv_dz)`, so the hot loops skip the zeros.
#[derive(Clone, Copy, Debug)]
pub(super) struct Slope {
    pub across: f64,
    pub du_dz: f64,
    pub dv_dz: f64,
}

impl Projector {
    /// From the shared camera.
    #[must_use]
    pub fn new(camera: &Camera) -> Self {
        let inverse = camera.world_from_camera.inverse();
        let dmat =
            |m: glam::Mat3A| DMat3::from_cols(m.x_axis.as_dvec3(), m.y_axis.as_dvec3(), m.z_axis.as_dvec3());
        Self {
            camera_from_world: dmat(inverse.matrix3),
            world_from_camera: dmat(camera.world_from_camera.matrix3),
            camera_offset: inverse.translation.as_dvec3(),
            focal_px: f64::from(camera.focal_px),
            principal_px: camera.principal_px.as_dvec2(),
        }
    }

    /// Where `est` puts `basis`'s anchors relative to the camera.
    pub(super) fn view(&self, basis: &LinearBasis, est: &Estimate) -> View {
        View {
            camera_from_model: self.camera_from_world * DMat3::from_quat(est.rotation),
            origin: self.camera_from_world * (basis.pivot + est.translation) + self.camera_offset,
        }
    }

    /// Projects a camera-space point; also returns the projection's derivative there.
    pub(super) fn project_camera(&self, c: DVec3) -> (DVec2, Slope) {
        let depth = (-c.z).max(1e-6);
        let across = self.focal_px / depth;
        let uv = DVec2::new(self.principal_px.x + across * c.x, self.principal_px.y - across * c.y);
        (uv, Slope { across, du_dz: across * c.x / depth, dv_dz: -across * c.y / depth })
    }

    /// Projects a world point.
    #[cfg(test)]
    #[must_use]
    pub fn project(&self, world: DVec3) -> DVec2 {
        self.project_camera(self.camera_from_world * world + self.camera_offset).0
    }

    /// A direction (a rotation vector or a translation) in camera axes, in world axes.
    pub(super) fn in_world_axes(&self, camera: DVec3) -> DVec3 {
        self.world_from_camera * camera
    }

    /// The camera's axes in world space (its rotation).
    pub(super) fn world_from_camera(&self) -> DMat3 {
        self.world_from_camera
    }

    /// A camera-space point in world space.
    pub(super) fn camera_to_world(&self, camera: DVec3) -> DVec3 {
        self.world_from_camera * (camera - self.camera_offset)
    }

    /// The focal length and the principal point, pixels.
    pub(super) fn intrinsics(&self) -> (f64, DVec2) {
        (self.focal_px, self.principal_px)
    }
}
