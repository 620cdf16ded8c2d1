//! Bounded Gauss–Newton on the reprojection error: head rotation, translation and the linear
//! basis's variables (weights in [0, 1], identity unbounded) fitted to 68 image points.
//!
//! Residuals are in pixels. The pose is updated on the left (`R ← exp([δ]×) R`, `t ← t + τ`, with
//! `δ` and `τ` solved for in camera axes, where the projection's derivative is sparse), the variables by
//! a projected step with an active set (a variable at a bound whose gradient pushes outward is
//! held there for that step), and every step is accepted only if it lowers the cost (otherwise
//! the damping grows, Levenberg–Marquardt style).

use glam::{DMat3, DQuat, DVec2, DVec3};

use super::basis::LinearBasis;
pub use super::normal::Workspace;
use super::normal::{accumulate, bounded_step};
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

/// Iteration limits and stopping rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iterations {
    /// At most this many accepted or rejected steps.
    pub max_steps: u32,
    /// Stop when the step's largest variable change is below this.
    pub tolerance: f64,
}

/// Squared reprojection error plus the ridge terms.
pub(super) fn cost(
    basis: &LinearBasis,
    projector: &Projector,
    observed: &[DVec2; 68],
    weights: &[f64; 68],
    est: &Estimate,
) -> f64 {
    let anchors = basis.anchors(&est.x);
    let view = projector.view(basis, est);
    let mut total = 0.0;
    for i in 0..68 {
        if weights[i] == 0.0 {
            continue;
        }
        let camera = view.camera_from_model * (anchors[i] - basis.pivot) + view.origin;
        total += weights[i] * (projector.project_camera(camera).0 - observed[i]).length_squared();
    }
    total + penalty(basis, &est.x)
}

/// The ridge and lasso terms of [`cost`] at `x`.
pub(super) fn penalty(basis: &LinearBasis, x: &[f64]) -> f64 {
    basis
        .columns
        .iter()
        .zip(x)
        .map(|(c, &x)| c.ridge * (x - c.prior).powi(2) + c.l1 * (x - c.prior).abs())
        .sum()
}

/// Fits `est` to `observed` (pixels) with per-landmark weights. Returns the final cost;
/// `work.converged` says whether the stopping rule, not the step limit, ended it.
pub fn fit(
    basis: &LinearBasis,
    projector: &Projector,
    observed: &[DVec2; 68],
    weights: &[f64; 68],
    est: &mut Estimate,
    iterations: Iterations,
    work: &mut Workspace,
) -> f64 {
    let mut damping = 1e-4;
    let mut current = cost(basis, projector, observed, weights, est);
    // The normal equations only change when a step is accepted; a rejected step just re-solves
    // them with more damping.
    let mut stale = true;
    work.converged = false;
    for _ in 0..iterations.max_steps {
        if stale {
            accumulate(basis, projector, observed, weights, est, work);
            stale = false;
        }
        if !bounded_step(basis, est, damping, work) {
            damping *= 10.0;
            continue;
        }
        let mut trial = Estimate {
            rotation: est.rotation,
            translation: est.translation,
            x: std::mem::take(&mut work.trial),
        };
        trial.x.clear();
        trial.x.extend_from_slice(&est.x);
        let mut largest = 0.0_f64;
        let step = &work.full_step;
        let delta_rotation = projector.in_world_axes(DVec3::new(step[0], step[1], step[2]));
        trial.translation += projector.in_world_axes(DVec3::new(step[3], step[4], step[5]));
        for (k, c) in basis.columns.iter().enumerate() {
            let before = trial.x[k];
            trial.x[k] = (before + work.full_step[6 + k]).clamp(c.lo, c.hi);
            largest = largest.max((trial.x[k] - before).abs());
        }
        largest = largest.max(delta_rotation.length());
        trial.rotation = (DQuat::from_scaled_axis(delta_rotation) * est.rotation).normalize();
        let trial_cost = cost(basis, projector, observed, weights, &trial);
        if trial_cost <= current {
            let improvement = current - trial_cost;
            current = trial_cost;
            stale = true;
            work.trial = std::mem::replace(&mut est.x, trial.x);
            est.rotation = trial.rotation;
            est.translation = trial.translation;
            damping = (damping * 0.3).max(1e-7);
            if largest < iterations.tolerance || improvement <= 1e-9 * current.max(1e-12) {
                work.converged = true;
                break;
            }
        } else {
            work.trial = trial.x;
            // A step that cannot lower the cost even by rounding error means convergence, and so
            // does a rejected step below the tolerance: more damping only shrinks it further (the
            // old rule ran on with damping up to 1e4 and cost ~4 wasted steps of a cold frame's 9).
            if largest < iterations.tolerance || trial_cost - current <= 1e-9 * current.max(1e-12) {
                work.converged = true;
                break;
            }
            // Multiplicative damping only bites near 1: jump there rather than creep up.
            damping = (damping * 10.0).max(0.1);
            if damping > 1e6 {
                break;
            }
        }
    }
    current
}
