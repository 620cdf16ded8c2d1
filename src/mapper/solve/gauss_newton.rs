//! Bounded Gauss–Newton on the reprojection error: head rotation, translation and the linear
//! basis's variables (weights in [0, 1], identity unbounded) fitted to 68 image points.
//!
//! Residuals are in pixels. The pose is updated on the left (`R ← exp([δ]×) R`, `t ← t + τ`, with
//! `δ` and `τ` solved for in camera axes, where the projection's derivative is sparse), the variables by
//! a projected step with an active set (a variable at a bound whose gradient pushes outward is
//! held there for that step), and every step is accepted only if it lowers the cost (otherwise
//! the damping grows, Levenberg–Marquardt style).

use glam::{DQuat, DVec2, DVec3};

use super::basis::LinearBasis;
pub use super::estimate::Estimate;
pub use super::normal::Workspace;
use super::normal::{accumulate, bounded_step, hold_rotation};
pub use super::projector::Projector;

/// Iteration limits and stopping rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iterations {
    /// At most this many accepted or rejected steps.
    pub max_steps: u32,
    /// Stop when the step's largest variable change is below this.
    pub tolerance: f64,
    /// Keep the rotation where the estimate starts and fit the rest.
    pub hold_rotation: bool,
}

impl Iterations {
    /// At most `max_steps` steps, stopping below `tolerance`, every variable free.
    #[must_use]
    pub fn free(max_steps: u32, tolerance: f64) -> Self {
        Self { max_steps, tolerance, hold_rotation: false }
    }
}

/// Squared reprojection error plus the ridge terms.
pub(super) fn cost(
    basis: &LinearBasis,
    projector: &Projector,
    observed: &[DVec2; 68],
    weights: &[f64; 68],
    est: &Estimate,
) -> f64 {
    let anchors = basis.anchors_at(&est.x, est.rotation);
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
            if iterations.hold_rotation {
                hold_rotation(work);
            }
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
