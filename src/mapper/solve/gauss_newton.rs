//! Bounded Gauss–Newton on the reprojection error: head rotation, translation and the linear
//! basis's variables (weights in [0, 1], identity unbounded) fitted to 68 image points.
//!
//! Residuals are in pixels. The pose is updated on the left (`R ← exp([δ]×) R`), the variables by
//! a projected step with an active set (a variable at a bound whose gradient pushes outward is
//! held there for that step), and every step is accepted only if it lowers the cost (otherwise
//! the damping grows, Levenberg–Marquardt style).

use glam::{DMat3, DQuat, DVec2, DVec3};

use super::basis::LinearBasis;
use super::cholesky::solve_in_place;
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
    fn project_with_jacobian(&self, world: DVec3) -> (DVec2, [DVec3; 2]) {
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

/// Reused buffers, so a frame allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    hessian: Vec<f64>,
    gradient: Vec<f64>,
    reduced: Vec<f64>,
    step: Vec<f64>,
    free: Vec<usize>,
    held: Vec<bool>,
    full_step: Vec<f64>,
    trial: Vec<f64>,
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
    let n = 6 + basis.columns.len();
    work.hessian.resize(n * n, 0.0);
    work.gradient.resize(n, 0.0);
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
            // A step that cannot lower the cost even by rounding error means convergence.
            if trial_cost - current <= 1e-9 * current.max(1e-12) {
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

/// The damped Gauss–Newton step within the bounds, into `work.full_step`: an active-set solve of
/// the box-constrained quadratic model. Variables at a bound whose gradient pushes outward are
/// held; a free variable whose step would cross a bound is moved onto it and held, and the rest
/// re-solved with that move folded into the right-hand side (a few rounds at most). Returns false
/// when the system is not positive definite.
fn bounded_step(basis: &LinearBasis, est: &Estimate, damping: f64, work: &mut Workspace) -> bool {
    let n = 6 + basis.columns.len();
    work.full_step.clear();
    work.full_step.resize(n, 0.0);
    work.held.clear();
    work.held.resize(n, false);
    for (k, c) in basis.columns.iter().enumerate() {
        let (x, g) = (est.x[k], work.gradient[6 + k]);
        let pinned = (x <= c.lo && g > 0.0) || (x >= c.hi && g < 0.0);
        work.held[6 + k] = pinned || work.hessian[(6 + k) * n + 6 + k] <= 0.0;
    }
    for _round in 0..8 {
        work.free.clear();
        work.free.extend((0..n).filter(|&i| !work.held[i]));
        let m = work.free.len();
        work.reduced.resize(m * m, 0.0);
        work.step.resize(m, 0.0);
        for (a, &i) in work.free.iter().enumerate() {
            for (b, &j) in work.free.iter().enumerate() {
                work.reduced[a * m + b] = work.hessian[i * n + j];
            }
            work.reduced[a * m + a] = work.reduced[a * m + a] * (1.0 + damping) + 1e-9;
            // −(g + H·Δ_held): held variables may have been moved onto a bound this step.
            let mut rhs = -work.gradient[i];
            for j in 0..n {
                if work.held[j] && work.full_step[j] != 0.0 {
                    rhs -= work.hessian[i * n + j] * work.full_step[j];
                }
            }
            work.step[a] = rhs;
        }
        if !solve_in_place(&mut work.reduced, &mut work.step, m) {
            return false;
        }
        let mut crossed = false;
        for (a, &i) in work.free.iter().enumerate() {
            work.full_step[i] = work.step[a];
            if i >= 6 {
                let c = &basis.columns[i - 6];
                let target = est.x[i - 6] + work.step[a];
                if target < c.lo || target > c.hi {
                    work.full_step[i] = target.clamp(c.lo, c.hi) - est.x[i - 6];
                    work.held[i] = true;
                    crossed = true;
                }
            }
        }
        if !crossed {
            break;
        }
    }
    true
}

/// The normal equations `H = JᵀWJ + ridge`, `g = JᵀW r + ridge·(x − prior)` at `est`.
fn accumulate(
    basis: &LinearBasis,
    projector: &Projector,
    observed: &[DVec2; 68],
    weights: &[f64; 68],
    est: &Estimate,
    work: &mut Workspace,
) {
    let n = 6 + basis.columns.len();
    work.hessian.iter_mut().for_each(|v| *v = 0.0);
    work.gradient.iter_mut().for_each(|v| *v = 0.0);
    let rotation = DMat3::from_quat(est.rotation);
    let anchors = basis.anchors(&est.x);
    // Column index and the two derivative rows (u, v) of each unknown touching landmark i.
    let mut cols: Vec<(usize, [f64; 2])> = Vec::with_capacity(64);
    for i in 0..68 {
        if weights[i] == 0.0 {
            continue;
        }
        let offset = rotation * (anchors[i] - basis.pivot);
        let world = basis.pivot + offset + est.translation;
        let (uv, [du, dv]) = projector.project_with_jacobian(world);
        let r = uv - observed[i];
        cols.clear();
        // ∂X/∂δ for X = p + exp([δ]×)·offset + t at δ = 0 is −[offset]×: column j is e_j × offset.
        for j in 0..3 {
            let mut e = DVec3::ZERO;
            e[j] = 1.0;
            let dx = e.cross(offset);
            cols.push((j, [du.dot(dx), dv.dot(dx)]));
        }
        for j in 0..3 {
            cols.push((3 + j, [du[j], dv[j]]));
        }
        for &(k, d) in &basis.support[i] {
            let dx = rotation * d;
            cols.push((6 + k, [du.dot(dx), dv.dot(dx)]));
        }
        let w = weights[i];
        for (a, &(ia, ja)) in cols.iter().enumerate() {
            work.gradient[ia] += w * (ja[0] * r.x + ja[1] * r.y);
            for &(ib, jb) in &cols[a..] {
                let h = w * (ja[0] * jb[0] + ja[1] * jb[1]);
                work.hessian[ia * n + ib] += h;
                if ia != ib {
                    work.hessian[ib * n + ia] += h;
                }
            }
        }
    }
    for (k, c) in basis.columns.iter().enumerate() {
        work.hessian[(6 + k) * n + 6 + k] += c.ridge;
        // The lasso only acts where x ≥ prior (see `Column::l1`), so its gradient is constant; at
        // x = prior it decides, with the data, whether the active set pins the variable there.
        work.gradient[6 + k] += c.ridge * (est.x[k] - c.prior) + c.l1;
    }
}
