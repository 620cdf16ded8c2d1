//! Bounded Gauss–Newton on the reprojection error: head rotation, translation and the linear
//! basis's variables (weights in [0, 1], identity unbounded) fitted to 68 image points.
//!
//! Residuals are in pixels. The pose is updated on the left (`R ← exp([δ]×) R`), the variables by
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
    camera_offset: DVec3,
    focal_px: f64,
    principal_px: DVec2,
}

impl Projector {
    /// From the shared camera.
    #[must_use]
    pub fn new(camera: &Camera) -> Self {
        let inverse = camera.world_from_camera.inverse();
        Self {
            camera_from_world: DMat3::from_cols(
                inverse.matrix3.x_axis.as_dvec3(),
                inverse.matrix3.y_axis.as_dvec3(),
                inverse.matrix3.z_axis.as_dvec3(),
            ),
            camera_offset: inverse.translation.as_dvec3(),
            focal_px: f64::from(camera.focal_px),
            principal_px: camera.principal_px.as_dvec2(),
        }
    }

    /// Projects a world point; also returns the 2×3 derivative rows (∂u/∂X, ∂v/∂X).
    pub(super) fn project_with_jacobian(&self, world: DVec3) -> (DVec2, [DVec3; 2]) {
        let c = self.camera_from_world * world + self.camera_offset;
        let depth = (-c.z).max(1e-6);
        let f = self.focal_px;
        let uv = DVec2::new(self.principal_px.x + f * c.x / depth, self.principal_px.y - f * c.y / depth);
        let du_dc = DVec3::new(f / depth, 0.0, f * c.x / (depth * depth));
        let dv_dc = DVec3::new(0.0, -f / depth, -f * c.y / (depth * depth));
        // (∂/∂X) = (∂/∂C) · camera_from_world
        let m = self.camera_from_world.transpose();
        (uv, [m * du_dc, m * dv_dc])
    }

    /// Projects a world point.
    #[must_use]
    pub fn project(&self, world: DVec3) -> DVec2 {
        self.project_with_jacobian(world).0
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
fn cost(
    basis: &LinearBasis,
    projector: &Projector,
    observed: &[DVec2; 68],
    weights: &[f64; 68],
    est: &Estimate,
) -> f64 {
    let anchors = basis.anchors(&est.x);
    let rotation = DMat3::from_quat(est.rotation);
    let mut total = 0.0;
    for i in 0..68 {
        let world = basis.pivot + rotation * (anchors[i] - basis.pivot) + est.translation;
        total += weights[i] * (projector.project(world) - observed[i]).length_squared();
    }
    for (c, &x) in basis.columns.iter().zip(&est.x) {
        total += c.ridge * (x - c.prior).powi(2) + c.l1 * (x - c.prior).abs();
    }
    total
}

/// Fits `est` to `observed` (pixels) with per-landmark weights. Returns the final cost.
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
        let delta_rotation = DVec3::new(work.full_step[0], work.full_step[1], work.full_step[2]);
        trial.translation += DVec3::new(work.full_step[3], work.full_step[4], work.full_step[5]);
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
                break;
            }
        } else {
            work.trial = trial.x;
            // A step that cannot lower the cost even by rounding error means convergence, and so
            // does a rejected step below the tolerance: more damping only shrinks it further (the
            // old rule ran on with damping up to 1e4 and cost ~4 wasted steps of a cold frame's 9).
            if largest < iterations.tolerance || trial_cost - current <= 1e-9 * current.max(1e-12) {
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
