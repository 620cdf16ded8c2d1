//! `mapper::Solve`: a model-based solver that fits head pose and bounded weights to the 2D
//! landmarks by minimising reprojection error against the avatar's landmark blendshape basis.

mod basis;
mod calibrate;
mod calibration;
pub(crate) mod cholesky;
mod detector;
mod estimate;
mod face_basis;
mod gauss_newton;
mod normal;
mod projector;
mod saved;
mod settings;
mod solver;
#[cfg(test)]
mod solver_tests;

pub use calibration::{SolveCalibration, NOT_NEUTRAL_WEIGHT};
pub use detector::{pose_features, DetectorProfile, DetectorProfileError, ErrorMode, POSE_FEATURES};
pub use saved::{image_camera, SolveFileError, FORMAT, VERSION};
pub use settings::SolveSettings;
pub use solver::Solve;

#[cfg(test)]
use basis::{Column, LinearBasis};
#[cfg(test)]
use gauss_newton::{fit, Estimate, Iterations, Projector, Workspace};

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec2, DVec3, EulerRot, Vec3};

    use super::*;
    use crate::camera::Camera;

    /// A face-sized cloud of anchors (metres) and ten sparse random shapes.
    fn synthetic_basis() -> LinearBasis {
        let mut state = 12345_u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 33) as f64 / (1u64 << 31) as f64) - 0.5
        };
        let mut neutral = [DVec3::ZERO; 68];
        for p in &mut neutral {
            *p = DVec3::new(next() * 0.14, next() * 0.16, 0.02 + next() * 0.06);
        }
        let columns = (0..10)
            .map(|k| {
                let mut deltas = [DVec3::ZERO; 68];
                for (i, d) in deltas.iter_mut().enumerate() {
                    if (i + k) % 4 == 0 {
                        *d = DVec3::new(next(), next(), next()) * 0.02;
                    }
                }
                Column { deltas, lo: 0.0, hi: 1.0, ridge: 0.0, prior: 0.0, l1: 0.0 }
            })
            .collect();
        LinearBasis::new(neutral, columns, DVec3::new(0.0, -0.05, -0.08))
    }

    /// `basis` with pose terms: every anchor drifts a few millimetres per unit of each pose feature.
    fn drifting(basis: LinearBasis) -> LinearBasis {
        let terms = (0..super::POSE_FEATURES)
            .map(|j| std::array::from_fn(|i| DVec3::new(0.004, -0.002, 0.003) * (((i + j) % 5) as f64 - 2.0)))
            .collect();
        basis.with_pose_terms(terms)
    }

    fn camera() -> Camera {
        Camera::look_at(Vec3::new(0.0, 0.0, 0.6), Vec3::ZERO, Vec3::Y, 25.0, 640, 480)
    }

    fn observe(basis: &LinearBasis, truth: &Estimate, projector: &Projector) -> [DVec2; 68] {
        let anchors = basis.anchors_at(&truth.x, truth.rotation);
        let r = glam::DMat3::from_quat(truth.rotation);
        anchors.map(|a| projector.project(basis.pivot + r * (a - basis.pivot) + truth.translation))
    }

    #[test]
    fn recovers_pose_and_bounded_weights_exactly_without_noise() {
        let basis = synthetic_basis();
        let projector = Projector::new(&camera());
        let truth = Estimate {
            rotation: DQuat::from_euler(EulerRot::YXZ, 0.4, -0.2, 0.1),
            translation: DVec3::new(0.01, -0.02, 0.03),
            x: vec![0.0, 0.7, 1.0, 0.0, 0.3, 0.0, 0.0, 0.9, 0.0, 0.1],
        };
        let observed = observe(&basis, &truth, &projector);
        let mut est = Estimate::initial(&basis);
        let mut work = Workspace::default();
        let cost =
            fit(&basis, &projector, &observed, &[1.0; 68], &mut est, Iterations::free(50, 1e-10), &mut work);
        assert!(cost < 1e-8, "cost {cost}");
        for (got, want) in est.x.iter().zip(&truth.x) {
            assert!((got - want).abs() < 1e-4, "{:?} vs {:?}", est.x, truth.x);
        }
        assert!(est.rotation.angle_between(truth.rotation) < 1e-5);
        assert!((est.translation - truth.translation).length() < 1e-5);
    }

    /// `est` moved along variable `j` by `h`: the pose on the left in camera axes, as the solver
    /// steps it (`R ← exp([δ]×) R`, `t ← t + τ`), or one basis variable.
    fn moved(projector: &Projector, est: &Estimate, j: usize, h: f64) -> Estimate {
        let mut e = est.clone();
        let mut d = DVec3::ZERO;
        match j {
            0..3 => {
                d[j] = h;
                e.rotation = DQuat::from_scaled_axis(projector.in_world_axes(d)) * e.rotation;
            }
            3..6 => {
                d[j - 3] = h;
                e.translation += projector.in_world_axes(d);
            }
            _ => e.x[j - 6] += h,
        }
        e
    }

    /// An oblique camera, so camera axes are not world axes, and per-landmark weights.
    fn oblique_setup() -> (Projector, [f64; 68]) {
        let camera =
            Camera::look_at(Vec3::new(0.35, 0.2, 0.5), Vec3::new(0.0, -0.02, 0.0), Vec3::Y, 25.0, 640, 480);
        (Projector::new(&camera), std::array::from_fn(|i| 0.5 + (i % 3) as f64 * 0.25))
    }

    #[test]
    fn the_gradient_matches_central_differences_of_the_cost() {
        // Without and with a detector profile's pose terms (anchors that drift as the head turns).
        for with_pose_terms in [false, true] {
            let mut basis = if with_pose_terms { drifting(synthetic_basis()) } else { synthetic_basis() };
            for (k, c) in basis.columns.iter_mut().enumerate() {
                c.ridge = 0.5 * k as f64;
                c.l1 = if k % 2 == 0 { 3.0 } else { 0.0 };
            }
            let (projector, weights) = oblique_setup();
            let truth = Estimate {
                rotation: DQuat::from_euler(EulerRot::YXZ, 0.3, -0.15, 0.05),
                translation: DVec3::new(0.01, -0.02, 0.03),
                x: (0..10).map(|k| 0.1 + 0.08 * k as f64).collect(),
            };
            let observed = observe(&basis, &truth, &projector);
            // Off the truth, every weight inside its bounds and above its prior (the lasso's kink).
            let est = Estimate {
                rotation: DQuat::from_euler(EulerRot::YXZ, 0.36, -0.09, 0.09),
                translation: DVec3::new(0.016, -0.025, 0.02),
                x: (0..10).map(|k| 0.15 + 0.07 * k as f64).collect(),
            };
            let mut work = Workspace::default();
            normal::accumulate(&basis, &projector, &observed, &weights, &est, &mut work);
            let cost = |e: &Estimate| gauss_newton::cost(&basis, &projector, &observed, &weights, e);
            let largest = work.gradient.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
            for j in 0..16 {
                let h = 1e-6;
                let numeric = (cost(&moved(&projector, &est, j, h)) - cost(&moved(&projector, &est, j, -h)))
                    / (2.0 * h);
                // `gradient` is half the cost's derivative.
                let analytic = 2.0 * work.gradient[j];
                assert!(
                    (numeric - analytic).abs() <= 1e-5 * analytic.abs() + 1e-9 * largest,
                    "variable {j}: central difference {numeric}, analytic {analytic}"
                );
            }
        }
    }

    #[test]
    fn the_gauss_newton_matrix_matches_second_differences_at_zero_residual() {
        // Without and with a detector profile's pose terms (anchors that drift as the head turns).
        for with_pose_terms in [false, true] {
            // Where every residual is zero, the cost's Hessian is exactly 2 (JᵀWJ + ridge).
            let mut basis = if with_pose_terms { drifting(synthetic_basis()) } else { synthetic_basis() };
            for (k, c) in basis.columns.iter_mut().enumerate() {
                c.ridge = 0.5 * k as f64;
            }
            let (projector, weights) = oblique_setup();
            let est = Estimate {
                rotation: DQuat::from_euler(EulerRot::YXZ, -0.25, 0.2, -0.1),
                translation: DVec3::new(-0.01, 0.015, 0.04),
                x: (0..10).map(|k| 0.2 + 0.06 * k as f64).collect(),
            };
            let observed = observe(&basis, &est, &projector);
            let mut work = Workspace::default();
            normal::accumulate(&basis, &projector, &observed, &weights, &est, &mut work);
            let cost = |e: &Estimate| gauss_newton::cost(&basis, &projector, &observed, &weights, e);
            let step = |j: usize| if j < 6 { 1e-4 } else { 1e-3 };
            for a in 0..16 {
                for b in a..16 {
                    let (ha, hb) = (step(a), step(b));
                    let at = |sa: f64, sb: f64| {
                        cost(&moved(&projector, &moved(&projector, &est, a, sa * ha), b, sb * hb))
                    };
                    let numeric =
                        (at(1.0, 1.0) - at(1.0, -1.0) - at(-1.0, 1.0) + at(-1.0, -1.0)) / (4.0 * ha * hb);
                    let analytic = 2.0 * work.hessian_at(a, b);
                    // Entries scaled by their diagonals (|H_ab| ≤ √(H_aa·H_bb)).
                    let scale = 2.0 * (work.hessian_at(a, a) * work.hessian_at(b, b)).sqrt();
                    assert!(
                        (numeric - analytic).abs() <= 1e-5 * scale,
                        "H[{a}][{b}]: second difference {numeric}, analytic {analytic}"
                    );
                }
            }
        }
    }

    #[test]
    fn weights_stay_inside_their_bounds() {
        let basis = synthetic_basis();
        let projector = Projector::new(&camera());
        // Observations that would need weights beyond 1 and below 0.
        let mut truth = Estimate::initial(&basis);
        truth.x = vec![1.6, -0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let observed = observe(&basis, &truth, &projector);
        let mut est = Estimate::initial(&basis);
        fit(
            &basis,
            &projector,
            &observed,
            &[1.0; 68],
            &mut est,
            Iterations::free(50, 1e-10),
            &mut Workspace::default(),
        );
        assert!(est.x.iter().all(|&x| (0.0..=1.0).contains(&x)), "{:?}", est.x);
        assert!((est.x[0] - 1.0).abs() < 1e-9 && est.x[1].abs() < 1e-9, "{:?}", est.x);
    }
}
