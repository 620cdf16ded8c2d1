//! The Gauss–Newton normal equations at an estimate and their damped, box-constrained step,
//! restricted to the variables a step can move.
//!
//! A weight at a bound whose gradient pushes outward is held for the whole step (rejected retries
//! included), so its Hessian row is never read: the normal equations are built only over the pose
//! and the other weights. On a typical frame that is ~13 of ~57 unknowns, which cut the
//! accumulation (the solver's hot loop, ~60% of a frame) several-fold.

use glam::{DVec2, DVec3};

use super::basis::LinearBasis;
use super::cholesky::solve_in_place;
use super::estimate::Estimate;
use super::projector::{Projector, Slope};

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
    /// Per landmark, the ∂u and ∂v rows over the six pose unknowns.
    pose_rows: Vec<[[f64; 6]; 2]>,
    /// Per active weight slot (from 6), its `H` entries against the six pose unknowns.
    pose_cross: Vec<[f64; 6]>,
    /// Per landmark, the derivatives of its (u, v) wrt its model-space anchor.
    model_rows: Vec<[DVec3; 2]>,
    /// One landmark's (slot, row) pairs for the outer product.
    landmark_rows: Vec<(usize, [f64; 2])>,
    /// Per active slot: held at its bound for this step.
    held: Vec<bool>,
    /// Per active slot: the bound it is held at is the upper one.
    at_upper: Vec<bool>,
    /// Per active slot: the step so far.
    delta: Vec<f64>,
    /// Per active slot: the damped diagonal of the model.
    diagonal: Vec<f64>,
    /// Slots solved for in an active-set round.
    free: Vec<usize>,
    reduced: Vec<f64>,
    step: Vec<f64>,
    /// The step over every variable (zero where pinned).
    pub(super) full_step: Vec<f64>,
    /// Spare variable buffer for trial estimates.
    pub(super) trial: Vec<f64>,
    /// Whether the last fit stopped by its convergence rule rather than its step limit.
    pub(super) converged: bool,
}

#[cfg(test)]
impl Workspace {
    /// `H` at variables `a` and `b` (numbered as in `gradient`), neither pinned.
    pub(super) fn hessian_at(&self, a: usize, b: usize) -> f64 {
        let (sa, sb) = (self.slot[a], self.slot[b]);
        assert!(sa != PINNED && sb != PINNED, "variables {a}, {b} must be active");
        self.hessian[sa * self.active.len() + sb]
    }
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
    work.pose_rows.resize(68, [[0.0; 6]; 2]);
    work.model_rows.resize(68, [DVec3::ZERO; 2]);
    let view = projector.view(basis, est);
    let model_from_camera = view.camera_from_model.transpose();
    let anchors = basis.anchors_at(&est.x, est.rotation);
    // With pose terms the anchors also move as the head turns: ∂c/∂δ gains camera_from_model ·
    // ∂drift/∂δ (δ in camera axes, so through world_from_camera).
    let drift_slopes = (!basis.pose_terms.is_empty()).then(|| {
        let world_from_camera = projector.world_from_camera();
        basis.drift_jacobian(est.rotation).map(|d| view.camera_from_model * d * world_from_camera)
    });
    let mut pose_gradient = [0.0; 6];
    for (i, &w) in weights.iter().enumerate() {
        if w == 0.0 {
            continue;
        }
        let o = view.camera_from_model * (anchors[i] - basis.pivot);
        let (uv, Slope { across, du_dz, dv_dz }) = projector.project_camera(o + view.origin);
        let r = uv - observed[i];
        // In camera axes, ∂c/∂δ for c = exp([δ]×)·o + origin + τ at δ = 0 is −[o]×, so a row's
        // rotation entries are o × (∂u/∂c) and its translation entries ∂u/∂c itself (see `Slope`).
        let mut rows = [
            [o.y * du_dz, o.z * across - o.x * du_dz, -o.y * across, across, 0.0, du_dz],
            [o.y * dv_dz + o.z * across, -o.x * dv_dz, -o.x * across, 0.0, -across, dv_dz],
        ];
        if let Some(slopes) = &drift_slopes {
            let m = slopes[i];
            for (k, c) in [m.x_axis, m.y_axis, m.z_axis].into_iter().enumerate() {
                rows[0][k] += across * c.x + du_dz * c.z;
                rows[1][k] += -across * c.y + dv_dz * c.z;
            }
        }
        work.pose_rows[i] = rows;
        for (g, (&ru, &rv)) in pose_gradient.iter_mut().zip(rows[0].iter().zip(&rows[1])) {
            *g += w * (ru * r.x + rv * r.y);
        }
        // A column moves the anchor by d in model space, the image point by (a·d, b·d).
        let a = model_from_camera.x_axis * across + model_from_camera.z_axis * du_dz;
        let b = model_from_camera.z_axis * dv_dz - model_from_camera.y_axis * across;
        work.model_rows[i] = [a, b];
        let pull = w * (a * r.x + b * r.y);
        for &(k, d) in &basis.support[i] {
            work.gradient[6 + k] += pull.dot(d);
        }
    }
    work.gradient[..6].copy_from_slice(&pose_gradient);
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
    // The pose block (dense, touched by every landmark) and the pose × weight block are summed in
    // local rows of six, which vectorise, rather than strided through `hessian`.
    let mut pose_block = [[0.0; 6]; 6];
    work.pose_cross.clear();
    work.pose_cross.resize(m - 6, [0.0; 6]);
    for (i, &w) in weights.iter().enumerate() {
        if w == 0.0 {
            continue;
        }
        let [u, v] = work.pose_rows[i];
        for (block_row, (&uj, &vj)) in pose_block.iter_mut().zip(u.iter().zip(&v)) {
            let (wu, wv) = (w * uj, w * vj);
            for (entry, (&ul, &vl)) in block_row.iter_mut().zip(u.iter().zip(&v)) {
                *entry += wu * ul + wv * vl;
            }
        }
        let [a, b] = work.model_rows[i];
        work.landmark_rows.clear();
        for &(k, d) in &basis.support[i] {
            let s = work.slot[6 + k];
            if s != PINNED {
                work.landmark_rows.push((s, [a.dot(d), b.dot(d)]));
            }
        }
        // Slots ascend along a landmark's support, so every product lands in the upper triangle.
        for (e, &(sa, ja)) in work.landmark_rows.iter().enumerate() {
            let (wa, wb) = (w * ja[0], w * ja[1]);
            for (entry, (&uj, &vj)) in work.pose_cross[sa - 6].iter_mut().zip(u.iter().zip(&v)) {
                *entry += wa * uj + wb * vj;
            }
            for &(sb, jb) in &work.landmark_rows[e..] {
                work.hessian[sa * m + sb] += wa * jb[0] + wb * jb[1];
            }
        }
    }
    for (j, block_row) in pose_block.iter().enumerate() {
        work.hessian[j * m..j * m + 6].copy_from_slice(block_row);
    }
    for (s, cross) in work.pose_cross.iter().enumerate() {
        for (j, &entry) in cross.iter().enumerate() {
            work.hessian[j * m + 6 + s] = entry;
        }
    }
    for a in 0..m {
        for b in 0..a {
            work.hessian[a * m + b] = work.hessian[b * m + a];
        }
    }
    for (s, &v) in work.active.iter().enumerate().skip(6) {
        work.hessian[s * m + s] += basis.columns[v - 6].ridge;
    }
}

/// Takes the rotation out of the normal equations built by [`accumulate`]: its rows and columns
/// become the identity and its gradient zero, so the step leaves it where it is and solves for the
/// rest exactly as if it were a constant.
pub(super) fn hold_rotation(work: &mut Workspace) {
    let m = work.active.len();
    for s in 0..3 {
        for t in 0..m {
            work.hessian[s * m + t] = 0.0;
            work.hessian[t * m + s] = 0.0;
        }
        work.hessian[s * m + s] = 1.0;
        work.gradient[s] = 0.0;
    }
}

/// Active-set rounds per step: each is one small Cholesky solve.
const MAX_ROUNDS: usize = 16;

/// The damped Gauss–Newton step within the bounds, into `work.full_step`: a primal active-set
/// solve of the box-constrained quadratic model over the active variables (pinned columns, see
/// [`accumulate`], stay put). From a zero step, each round solves for the free variables with the
/// held ones fixed, walks towards that solution only as far as the first bound it meets (which
/// then joins the held set), and once a solve stays inside, releases the held variable whose
/// multiplier most wants it back inside. Every round lowers the model, so the step is a descent
/// step; clamping every crossing variable at once (the old rule) was not, and made ~40% of cold
/// frames' first full steps climb. Returns false when the system is not positive definite.
pub(super) fn bounded_step(basis: &LinearBasis, est: &Estimate, damping: f64, work: &mut Workspace) -> bool {
    let n = 6 + basis.columns.len();
    let m = work.active.len();
    work.delta.clear();
    work.delta.resize(m, 0.0);
    work.held.clear();
    work.held.resize(m, false);
    work.at_upper.clear();
    work.at_upper.resize(m, false);
    // The damped diagonal; off the diagonal the model's matrix is `work.hessian` as built.
    work.diagonal.clear();
    work.diagonal.extend((0..m).map(|s| work.hessian[s * m + s] * (1.0 + damping) + 1e-9));
    for _round in 0..MAX_ROUNDS {
        work.free.clear();
        work.free.extend((0..m).filter(|&s| !work.held[s]));
        let f = work.free.len();
        work.reduced.resize(f * f, 0.0);
        work.step.resize(f, 0.0);
        for (a, &sa) in work.free.iter().enumerate() {
            let row = &work.hessian[sa * m..(sa + 1) * m];
            for (b, &sb) in work.free.iter().enumerate() {
                work.reduced[a * f + b] = row[sb];
            }
            work.reduced[a * f + a] = work.diagonal[sa];
            // −(g + H·Δ_held): held variables sit on their bounds.
            let mut rhs = -work.gradient[work.active[sa]];
            for (sb, &held) in work.held.iter().enumerate() {
                if held {
                    rhs -= row[sb] * work.delta[sb];
                }
            }
            work.step[a] = rhs;
        }
        if !solve_in_place(&mut work.reduced, &mut work.step, f) {
            return false;
        }
        // The ratio test: how far towards the solve's answer before a free weight meets a bound.
        // Every weight meeting one there is held (at a zero reach, often several at once).
        let mut reach = 1.0_f64;
        for (a, &s) in work.free.iter().enumerate() {
            if let Some((t, _, _)) = crossing(basis, est, work.active[s], work.delta[s], work.step[a]) {
                reach = reach.min(t);
            }
        }
        let mut blocked = false;
        for (a, &s) in work.free.iter().enumerate() {
            match crossing(basis, est, work.active[s], work.delta[s], work.step[a]) {
                Some((t, at, upper)) if t <= reach => {
                    work.delta[s] = at;
                    work.held[s] = true;
                    work.at_upper[s] = upper;
                    blocked = true;
                }
                _ => work.delta[s] += reach * (work.step[a] - work.delta[s]),
            }
        }
        if blocked {
            continue;
        }
        // Inside the box: release the held variable whose model gradient points inside the most.
        let mut release = None;
        let mut strongest = 0.0;
        for s in 0..m {
            if !work.held[s] {
                continue;
            }
            let row = &work.hessian[s * m..(s + 1) * m];
            let mut slope = work.gradient[work.active[s]];
            for (sb, (&h, &d)) in row.iter().zip(&work.delta).enumerate() {
                slope += if sb == s { work.diagonal[s] * d } else { h * d };
            }
            // Inward is +x at the lower bound and −x at the upper one.
            let inward = if work.at_upper[s] { slope } else { -slope };
            if inward > strongest {
                strongest = inward;
                release = Some(s);
            }
        }
        match release {
            Some(s) => work.held[s] = false,
            None => break,
        }
    }
    work.full_step.clear();
    work.full_step.resize(n, 0.0);
    for (&v, &d) in work.active.iter().zip(&work.delta) {
        work.full_step[v] = d;
    }
    true
}

/// Where variable `v`, moving from step `from` to step `to`, leaves its box: the fraction of
/// the way, the step onto the bound, and whether that bound is the upper one. Pose unknowns are
/// unbounded.
fn crossing(basis: &LinearBasis, est: &Estimate, v: usize, from: f64, to: f64) -> Option<(f64, f64, bool)> {
    let k = v.checked_sub(6)?;
    let c = &basis.columns[k];
    let x = est.x[k];
    let (bound, upper) = if x + to < c.lo {
        (c.lo, false)
    } else if x + to > c.hi {
        (c.hi, true)
    } else {
        return None;
    };
    Some((((bound - x - from) / (to - from)).clamp(0.0, 1.0), bound - x, upper))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapper::solve::basis::Column;

    /// Two weights in [0, 1] at 0 with the model `gᵀδ + ½δᵀHδ` (pose decoupled, identity).
    fn two_weight_model(g: [f64; 2], h: [[f64; 2]; 2]) -> (LinearBasis, Estimate, Workspace) {
        let column = Column { deltas: [DVec3::X; 68], lo: 0.0, hi: 1.0, ridge: 0.0, prior: 0.0, l1: 0.0 };
        let basis = LinearBasis::new([DVec3::ZERO; 68], vec![column.clone(), column], DVec3::ZERO);
        let est = Estimate::initial(&basis);
        let mut work = Workspace { active: (0..8).collect(), ..Workspace::default() };
        work.gradient = vec![0.0; 8];
        work.gradient[6..].copy_from_slice(&g);
        work.hessian = vec![0.0; 64];
        for s in 0..6 {
            work.hessian[s * 8 + s] = 1.0;
        }
        for (a, row) in h.iter().enumerate() {
            for (b, &v) in row.iter().enumerate() {
                work.hessian[(6 + a) * 8 + 6 + b] = v;
            }
        }
        (basis, est, work)
    }

    #[test]
    fn the_bounded_step_is_the_box_constrained_minimum() {
        // Unconstrained, the model wants δ ≈ (11.1, −8.9); with the first weight on its upper
        // bound the second's optimum is −(g₂ + H₂₁·1)/H₂₂ = 0.1, inside. Clamping both crossing
        // weights at once would leave the second at 0, where the model still falls towards 0.1.
        let (basis, est, mut work) = two_weight_model([-3.0, -1.0], [[1.0, 0.9], [0.9, 1.0]]);
        assert!(bounded_step(&basis, &est, 0.0, &mut work));
        let step = &work.full_step[6..];
        assert!((step[0] - 1.0).abs() < 1e-9 && (step[1] - 0.1).abs() < 1e-6, "{step:?}");
        assert!(work.full_step[..6].iter().all(|&d| d == 0.0));
    }

    #[test]
    fn a_weight_the_model_pushes_out_of_its_box_stays_on_the_bound() {
        // The second weight's slope at the first's optimum (δ₁ = 0.5) is 0.2 + 0.5·0.5 > 0, out.
        let (basis, est, mut work) = two_weight_model([-0.5, 0.2], [[1.0, 0.5], [0.5, 1.0]]);
        assert!(bounded_step(&basis, &est, 0.0, &mut work));
        let step = &work.full_step[6..];
        assert!((step[0] - 0.5).abs() < 1e-6 && step[1] == 0.0, "{step:?}");
    }
}
