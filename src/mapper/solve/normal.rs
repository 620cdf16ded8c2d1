//! The Gauss–Newton normal equations at an estimate and their damped, box-constrained step,
//! restricted to the variables a step can move.
//!
//! A weight at a bound whose gradient pushes outward is held for the whole step (rejected retries
//! included), so its Hessian row is never read: the normal equations are built only over the pose
//! and the other weights. On a typical frame that is ~13 of ~57 unknowns, which cut the
//! accumulation (the solver's hot loop, ~60% of a frame) several-fold.

use glam::{DMat3, DVec2, DVec3};

use super::basis::LinearBasis;
use super::cholesky::solve_in_place;
use super::gauss_newton::{Estimate, Projector};

/// Marks a variable outside the step's active list.
const PINNED: usize = usize::MAX;

/// Reused buffers, so a frame allocates nothing once warm.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    /// Cost gradient over every variable: 3 rotation, 3 translation, then the basis columns.
    pub(super) gradient: Vec<f64>,
    /// The variables the step may move, ascending: the pose, then every column not pinned.
    active: Vec<usize>,
    /// Each variable's position in `active`, or [`PINNED`].
    slot: Vec<usize>,
    /// `H` over `active`, row-major.
    hessian: Vec<f64>,
    /// Per landmark, the (∂u, ∂v) rows of the six pose unknowns.
    pose_rows: Vec<[[f64; 2]; 6]>,
    /// Per landmark support entry (landmark-major, as `LinearBasis::support`), its (∂u, ∂v) row.
    column_rows: Vec<[f64; 2]>,
    /// One landmark's (slot, row) pairs for the outer product.
    landmark_rows: Vec<(usize, [f64; 2])>,
    /// Per active slot: held at its bound for this step.
    held: Vec<bool>,
    /// Slots solved for in an active-set round.
    free: Vec<usize>,
    reduced: Vec<f64>,
    step: Vec<f64>,
    /// The step over every variable (zero where pinned).
    pub(super) full_step: Vec<f64>,
    /// Spare variable buffer for trial estimates.
    pub(super) trial: Vec<f64>,
}

/// Builds the gradient over every variable, decides which columns are pinned at a bound, and
/// builds `H = JᵀWJ + ridge` over the rest: the normal equations at `est`.
pub(super) fn accumulate(
    basis: &LinearBasis,
    projector: &Projector,
    observed: &[DVec2; 68],
    weights: &[f64; 68],
    est: &Estimate,
    work: &mut Workspace,
) {
    let n = 6 + basis.columns.len();
    work.gradient.clear();
    work.gradient.resize(n, 0.0);
    work.pose_rows.resize(68, [[0.0; 2]; 6]);
    work.column_rows.clear();
    let rotation = DMat3::from_quat(est.rotation);
    let anchors = basis.anchors(&est.x);
    for i in 0..68 {
        let support = &basis.support[i];
        if weights[i] == 0.0 {
            work.column_rows.resize(work.column_rows.len() + support.len(), [0.0; 2]);
            continue;
        }
        let offset = rotation * (anchors[i] - basis.pivot);
        let world = basis.pivot + offset + est.translation;
        let (uv, [du, dv]) = projector.project_with_jacobian(world);
        let r = uv - observed[i];
        let w = weights[i];
        let pose = &mut work.pose_rows[i];
        // ∂X/∂δ for X = p + exp([δ]×)·offset + t at δ = 0 is −[offset]×: column j is e_j × offset.
        for (j, row) in pose.iter_mut().take(3).enumerate() {
            let mut e = DVec3::ZERO;
            e[j] = 1.0;
            let dx = e.cross(offset);
            *row = [du.dot(dx), dv.dot(dx)];
        }
        for (j, row) in pose.iter_mut().skip(3).enumerate() {
            *row = [du[j], dv[j]];
        }
        for (j, row) in pose.iter().enumerate() {
            work.gradient[j] += w * (row[0] * r.x + row[1] * r.y);
        }
        for &(k, d) in support {
            let dx = rotation * d;
            let row = [du.dot(dx), dv.dot(dx)];
            work.gradient[6 + k] += w * (row[0] * r.x + row[1] * r.y);
            work.column_rows.push(row);
        }
    }
    // Everything here is half the cost's derivative (the data term's ½·2 cancels): ridge·(x − p)
    // for ridge·(x − p)², and l1/2 for the lasso. The lasso once entered whole, so the steps aimed
    // at twice the lasso the cost accepted by, and near the optimum they were rejected in turn
    // (28–36% of all steps); the defaults now carry the doubled value the steps converged to.
    for (k, c) in basis.columns.iter().enumerate() {
        // The lasso only acts where x ≥ prior (see `Column::l1`), so its gradient is constant; at
        // x = prior it decides, with the data, whether the active set pins the variable there.
        work.gradient[6 + k] += c.ridge * (est.x[k] - c.prior) + 0.5 * c.l1;
    }
    work.active.clear();
    work.active.extend(0..6);
    work.slot.clear();
    work.slot.extend(0..6);
    for (k, c) in basis.columns.iter().enumerate() {
        let (x, g) = (est.x[k], work.gradient[6 + k]);
        if (x <= c.lo && g > 0.0) || (x >= c.hi && g < 0.0) {
            work.slot.push(PINNED);
        } else {
            work.slot.push(work.active.len());
            work.active.push(6 + k);
        }
    }
    let m = work.active.len();
    work.hessian.clear();
    work.hessian.resize(m * m, 0.0);
    let mut entry = 0;
    for ((support, &w), pose) in basis.support.iter().zip(weights).zip(&work.pose_rows) {
        let rows = &work.column_rows[entry..entry + support.len()];
        entry += support.len();
        if w == 0.0 {
            continue;
        }
        work.landmark_rows.clear();
        work.landmark_rows.extend(pose.iter().enumerate().map(|(j, &row)| (j, row)));
        for (&(k, _), &row) in support.iter().zip(rows) {
            let s = work.slot[6 + k];
            if s != PINNED {
                work.landmark_rows.push((s, row));
            }
        }
        for (a, &(sa, ja)) in work.landmark_rows.iter().enumerate() {
            for &(sb, jb) in &work.landmark_rows[a..] {
                let h = w * (ja[0] * jb[0] + ja[1] * jb[1]);
                work.hessian[sa * m + sb] += h;
                if sa != sb {
                    work.hessian[sb * m + sa] += h;
                }
            }
        }
    }
    for (s, &v) in work.active.iter().enumerate().skip(6) {
        work.hessian[s * m + s] += basis.columns[v - 6].ridge;
    }
}

/// The damped Gauss–Newton step within the bounds, into `work.full_step`: an active-set solve of
/// the box-constrained quadratic model. Pinned columns (see [`accumulate`]) stay put; a free
/// variable whose step would cross a bound is moved onto it and held, and the rest re-solved with
/// that move folded into the right-hand side (a few rounds at most). Returns false when the
/// system is not positive definite.
pub(super) fn bounded_step(basis: &LinearBasis, est: &Estimate, damping: f64, work: &mut Workspace) -> bool {
    let n = 6 + basis.columns.len();
    let m = work.active.len();
    work.full_step.clear();
    work.full_step.resize(n, 0.0);
    work.held.clear();
    work.held.extend((0..m).map(|s| s >= 6 && work.hessian[s * m + s] <= 0.0));
    for _round in 0..8 {
        work.free.clear();
        work.free.extend((0..m).filter(|&s| !work.held[s]));
        let f = work.free.len();
        work.reduced.resize(f * f, 0.0);
        work.step.resize(f, 0.0);
        for (a, &sa) in work.free.iter().enumerate() {
            for (b, &sb) in work.free.iter().enumerate() {
                work.reduced[a * f + b] = work.hessian[sa * m + sb];
            }
            work.reduced[a * f + a] = work.reduced[a * f + a] * (1.0 + damping) + 1e-9;
            // −(g + H·Δ_held): held variables may have been moved onto a bound this step.
            let mut rhs = -work.gradient[work.active[sa]];
            for (sb, &vb) in work.active.iter().enumerate() {
                if work.held[sb] && work.full_step[vb] != 0.0 {
                    rhs -= work.hessian[sa * m + sb] * work.full_step[vb];
                }
            }
            work.step[a] = rhs;
        }
        if !solve_in_place(&mut work.reduced, &mut work.step, f) {
            return false;
        }
        let mut crossed = false;
        for (a, &s) in work.free.iter().enumerate() {
            let v = work.active[s];
            work.full_step[v] = work.step[a];
            if v >= 6 {
                let c = &basis.columns[v - 6];
                let target = est.x[v - 6] + work.step[a];
                if target < c.lo || target > c.hi {
                    work.full_step[v] = target.clamp(c.lo, c.hi) - est.x[v - 6];
                    work.held[s] = true;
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
