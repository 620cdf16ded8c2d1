//! The `Solve` mapper: calibrates identity and pose on the neutral lead-in, then fits every frame's
//! pose and bounded weights to its landmarks, warm-started from the last two frames.

use glam::{DQuat, DVec2, EulerRot};

use super::basis::LinearBasis;
use super::face_basis::{expression_basis, identity_basis, rigid_face, rigid_landmark_weights};
use super::gauss_newton::{fit, Estimate, Iterations, Projector, Workspace};
use crate::blendshape::{Blendshape, Weights};
use crate::camera::Camera;
use crate::face::identity::Identity;
use crate::face::FaceModel;
use crate::landmarks::Landmarks;
use crate::mapper::{Mapper, MapperOutput};
use crate::pose::HeadPose;

/// How the solver weighs data against its priors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveSettings {
    /// Ridge on every weight, in px² per unit² (the data term is in px²).
    pub ridge_px2: f64,
    /// Extra ridge on the weaker member of each confusable pair (`faces.md` §3), so the pair
    /// shares weight smoothly instead of trading it.
    pub confusable_ridge_px2: f64,
    /// Lasso on every weight, px² per unit: keeps inactive shapes at zero under noise.
    pub lasso_px2: f64,
    /// Weight of jaw-line points 0–16 except the chin 8: 1 for anchored contours; lower when the
    /// detector slides them along the silhouette.
    pub jaw_outline_weight: f64,
    /// Gauss–Newton steps for a frame without a warm start.
    pub cold_steps: u32,
    /// Gauss–Newton steps for a warm-started frame.
    pub warm_steps: u32,
    /// Pose-only steps that align the neutral face before a frame without a warm start.
    pub rigid_steps: u32,
    /// A fit stops once an accepted step moves no weight (units) and no rotation (radians) by
    /// more than this.
    pub tolerance: f64,
}

impl Default for SolveSettings {
    fn default() -> Self {
        Self {
            ridge_px2: 0.05,
            lasso_px2: 12.0,
            confusable_ridge_px2: 1.0,
            jaw_outline_weight: 1.0,
            cold_steps: 10,
            warm_steps: 3,
            rigid_steps: 2,
            tolerance: 1e-3,
        }
    }
}

/// What calibration found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveCalibration {
    /// The estimated face shape.
    pub identity: Identity,
    /// The lead-in's mean head pose.
    pub pose: HeadPose,
    /// Root-mean-square reprojection residual of the fitted neutral face, pixels.
    pub rms_residual_px: f64,
}

/// The model-based mapper.
#[derive(Clone, Debug)]
pub struct Solve {
    model: FaceModel,
    projector: Projector,
    settings: SolveSettings,
    landmark_weights: [f64; 68],
    basis: LinearBasis,
    /// The basis's neutral anchors alone: the rigid face a cold start aligns first.
    rigid: LinearBasis,
    /// `landmark_weights` on the landmarks no expression moves, zero elsewhere: what the rigid
    /// alignment fits.
    rigid_weights: [f64; 68],
    shapes: Vec<Blendshape>,
    calibrated: Estimate,
    /// The last frame's time (seconds) and estimate.
    previous: Option<(f64, Estimate)>,
    /// The frame before it, for a constant-velocity start.
    earlier: Option<(f64, Estimate)>,
    work: Workspace,
    calibration: Option<SolveCalibration>,
}

impl Solve {
    /// A solver for the avatar's face model seen through `camera`, uncalibrated (neutral identity).
    #[must_use]
    pub fn new(model: FaceModel, camera: &Camera, settings: SolveSettings) -> Self {
        let mut landmark_weights = [1.0; 68];
        for (i, w) in landmark_weights.iter_mut().enumerate().take(17) {
            if i != 8 {
                *w = settings.jaw_outline_weight;
            }
        }
        let (basis, shapes) = expression_basis(&model, &Identity::NEUTRAL, &settings);
        let calibrated = Estimate::initial(&basis);
        let rigid = rigid_face(&basis);
        let rigid_weights = rigid_landmark_weights(&basis, &landmark_weights);
        Self {
            model,
            projector: Projector::new(camera),
            settings,
            landmark_weights,
            basis,
            rigid,
            rigid_weights,
            shapes,
            calibrated,
            previous: None,
            earlier: None,
            work: Workspace::default(),
            calibration: None,
        }
    }

    /// The calibration result, once [`Solve::calibrate`] ran.
    #[must_use]
    pub fn calibration(&self) -> Option<&SolveCalibration> {
        self.calibration.as_ref()
    }

    /// Estimates identity and pose from neutral frames (the seed's first second, §2.3) and
    /// rebuilds the expression basis for that identity.
    pub fn calibrate(&mut self, frames: &[Landmarks]) -> SolveCalibration {
        let count = frames.len().max(1) as f64;
        let mut mean = [DVec2::ZERO; 68];
        for frame in frames {
            for (m, p) in mean.iter_mut().zip(frame.points()) {
                *m += p.as_dvec2() / count;
            }
        }
        let identity_basis = identity_basis(&self.model);
        let mut est = Estimate::initial(&identity_basis);
        let cost = fit(
            &identity_basis,
            &self.projector,
            &mean,
            &self.landmark_weights,
            &mut est,
            Iterations { max_steps: 60, tolerance: 1e-9 },
            &mut self.work,
        );
        let identity =
            Identity::from_array(est.x.iter().map(|&x| x as f32).collect::<Vec<_>>().try_into().expect("7"));
        let (basis, shapes) = expression_basis(&self.model, &identity, &self.settings);
        self.rigid = rigid_face(&basis);
        self.rigid_weights = rigid_landmark_weights(&basis, &self.landmark_weights);
        self.basis = basis;
        self.shapes = shapes;
        self.calibrated = Estimate {
            rotation: est.rotation,
            translation: est.translation,
            x: vec![0.0; self.shapes.len()],
        };
        self.reset();
        let total_weight: f64 = self.landmark_weights.iter().sum();
        let calibration = SolveCalibration {
            identity,
            pose: to_head_pose(&self.calibrated),
            rms_residual_px: (cost / total_weight).sqrt(),
        };
        self.calibration = Some(calibration);
        calibration
    }

    /// Fits one frame, starting from `start`.
    fn solve_from(
        &mut self,
        landmarks: &Landmarks,
        mut start: Estimate,
        steps: u32,
    ) -> (MapperOutput, Estimate) {
        let observed = landmarks.points().map(|p| p.as_dvec2());
        fit(
            &self.basis,
            &self.projector,
            &observed,
            &self.landmark_weights,
            &mut start,
            Iterations { max_steps: steps, tolerance: self.settings.tolerance },
            &mut self.work,
        );
        let mut weights = Weights::NEUTRAL;
        for (shape, &x) in self.shapes.iter().zip(&start.x) {
            weights[*shape] = x as f32;
        }
        (MapperOutput { weights, pose: to_head_pose(&start) }, start)
    }

    /// The calibrated estimate with its pose re-fitted rigidly (neutral expression) to `landmarks`:
    /// Gauss–Newton from the calibrated pose otherwise spends its first steps letting the weights
    /// absorb a head turn (up to 20° in the bench), then undoing it. Two pose-only steps (6×6
    /// systems, no weight columns) took a cold frame from 4.8 full steps to 3.3. They fit only the
    /// landmarks no expression moves (see [`rigid_landmark_weights`]): a fifth of the work per
    /// step, and an open mouth no longer tilts the start.
    fn cold_start(&mut self, landmarks: &Landmarks) -> Estimate {
        let observed = landmarks.points().map(|p| p.as_dvec2());
        let mut pose = Estimate {
            rotation: self.calibrated.rotation,
            translation: self.calibrated.translation,
            x: Vec::new(),
        };
        fit(
            &self.rigid,
            &self.projector,
            &observed,
            &self.rigid_weights,
            &mut pose,
            Iterations { max_steps: self.settings.rigid_steps, tolerance: self.settings.tolerance },
            &mut self.work,
        );
        Estimate { rotation: pose.rotation, translation: pose.translation, x: self.calibrated.x.clone() }
    }

    /// Fits one frame on its own, from the calibrated pose (rigidly re-aligned) and neutral weights.
    pub fn solve_single(&mut self, landmarks: &Landmarks) -> MapperOutput {
        let start = self.cold_start(landmarks);
        let steps = self.settings.cold_steps;
        self.solve_from(landmarks, start, steps).0
    }
}

impl Mapper for Solve {
    fn map(&mut self, t_s: f64, landmarks: &Landmarks) -> MapperOutput {
        let (start, steps) = match self.previous.take() {
            Some((previous_t_s, previous)) => {
                (self.predict(t_s, previous_t_s, previous), self.settings.warm_steps)
            }
            None => (self.cold_start(landmarks), self.settings.cold_steps),
        };
        let (output, estimate) = self.solve_from(landmarks, start, steps);
        self.previous = Some((t_s, estimate));
        output
    }

    fn reset(&mut self) {
        self.previous = None;
        self.earlier = None;
    }
}

impl Solve {
    /// The start for the frame at `t_s`: the last estimate moved on at the velocity of the last
    /// two (pose and weights, the weights clamped to their bounds), or the last estimate alone
    /// after one frame. Starting from the last estimate left 6× the converged cost on the bench's
    /// sequence; the prediction took warm frames from 2.2 Gauss–Newton steps to 1.5.
    fn predict(&mut self, t_s: f64, previous_t_s: f64, previous: Estimate) -> Estimate {
        let Some((earlier_t_s, mut start)) = self.earlier.take() else {
            self.earlier = Some((previous_t_s, previous.clone()));
            return previous;
        };
        // The velocity is per second, carried over this frame's interval; capped at twice the
        // last interval so a gap in the timestamps does not fling the start away.
        let ratio = (t_s - previous_t_s) / (previous_t_s - earlier_t_s);
        let ratio = if ratio.is_finite() { ratio.clamp(0.0, 2.0) } else { 0.0 };
        let mut turn = previous.rotation * start.rotation.inverse();
        if turn.w < 0.0 {
            turn = -turn;
        }
        start.rotation =
            (DQuat::from_scaled_axis(turn.to_scaled_axis() * ratio) * previous.rotation).normalize();
        start.translation = previous.translation + ratio * (previous.translation - start.translation);
        for ((x, &now), c) in start.x.iter_mut().zip(&previous.x).zip(&self.basis.columns) {
            *x = (now + ratio * (now - *x)).clamp(c.lo, c.hi);
        }
        self.earlier = Some((previous_t_s, previous));
        start
    }
}

fn to_head_pose(est: &Estimate) -> HeadPose {
    let (yaw, pitch, roll) = est.rotation.to_euler(EulerRot::YXZ);
    HeadPose {
        yaw: yaw.to_degrees() as f32,
        pitch: pitch.to_degrees() as f32,
        roll: roll.to_degrees() as f32,
        translation: est.translation.as_vec3(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::{FaceParams, Generator};

    fn bundled() -> Generator {
        let avatar =
            crate::avatar::load(std::path::Path::new(crate::avatar::BUNDLED_PATH)).expect("bundled avatar");
        Generator::from_avatar(&avatar).expect("anchors")
    }

    fn calibrated(generator: &Generator, identity: Identity, settings: SolveSettings) -> Solve {
        let lead_in: Vec<_> = (0..10)
            .map(|k| {
                generator
                    .generate(&FaceParams { identity, sample: k, ..FaceParams::default() })
                    .unwrap()
                    .landmarks
            })
            .collect();
        let mut solve = Solve::new(generator.model().clone(), generator.camera(), settings);
        solve.calibrate(&lead_in);
        solve
    }

    fn face(generator: &Generator, identity: Identity, weights: Weights, pose: HeadPose) -> Landmarks {
        generator
            .generate(&FaceParams { weights, pose, identity, ..FaceParams::default() })
            .unwrap()
            .landmarks
    }

    /// The cost's minimum near `start`: Gauss–Newton run to a tight tolerance.
    fn optimum(solve: &Solve, landmarks: &Landmarks, start: Estimate) -> Estimate {
        let mut reference = solve.clone();
        reference.settings.tolerance = 1e-10;
        reference.solve_from(landmarks, start, 200).1
    }

    /// The largest weight difference and the rotation between two estimates, degrees.
    fn distance(a: &Estimate, b: &Estimate) -> (f64, f64) {
        let weights = a.x.iter().zip(&b.x).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        (weights, a.rotation.angle_between(b.rotation).to_degrees())
    }

    fn angle_deg(est: &Estimate, pose: &HeadPose) -> f64 {
        est.rotation.angle_between(pose.rotation().as_dquat()).to_degrees()
    }

    #[test]
    fn the_rigid_alignment_fits_only_landmarks_no_expression_moves() {
        let generator = bundled();
        let solve = calibrated(&generator, Identity::random(2, 0), SolveSettings::default());
        let fitted: Vec<usize> = (0..68).filter(|&i| solve.rigid_weights[i] > 0.0).collect();
        assert!(fitted.len() >= 6, "{fitted:?}");
        for i in 27..=30 {
            assert!(fitted.contains(&i), "nose bridge {i} missing from {fitted:?}");
        }
        assert!(fitted.iter().all(|i| !(48..68).contains(i)), "mouth points in {fitted:?}");
    }

    #[test]
    fn a_cold_frame_starts_near_the_pose_despite_an_open_mouth_and_converges_to_the_optimum() {
        let generator = bundled();
        let identity = Identity::random(2, 0);
        let mut solve = calibrated(&generator, identity, SolveSettings::default());
        let mut weights = Weights::NEUTRAL;
        weights[Blendshape::JawOpen] = 0.8;
        weights[Blendshape::MouthSmileL] = 0.5;
        let pose = HeadPose::from_degrees(22.0, -12.0, 4.0);
        let landmarks = face(&generator, identity, weights, pose);
        let start = solve.cold_start(&landmarks);
        let from_calibration = angle_deg(&solve.calibrated, &pose);
        assert!(
            angle_deg(&start, &pose) < 0.1 * from_calibration,
            "{} vs {from_calibration}",
            angle_deg(&start, &pose)
        );
        let (output, estimate) =
            solve.clone().solve_from(&landmarks, start.clone(), solve.settings.cold_steps);
        assert_eq!(solve.solve_single(&landmarks), output);
        let (weights_off, degrees_off) = distance(&estimate, &optimum(&solve, &landmarks, start));
        assert!(weights_off < 2e-3 && degrees_off < 2e-3, "{weights_off} {degrees_off}°");
        // The optimum itself is near the truth: the lasso and ridge shrink a weight by a few
        // hundredths, and the pose makes up for some of it.
        for shape in Blendshape::ALL {
            assert!(
                (output.weights[shape] - weights[shape]).abs() < 0.05,
                "{shape:?}: {}",
                output.weights[shape]
            );
        }
        assert!(angle_deg(&estimate, &pose) < 0.3, "{:?}", output.pose);
    }

    #[test]
    fn warm_frames_start_from_the_constant_velocity_prediction_and_converge_better_for_it() {
        let generator = bundled();
        let identity = Identity::random(2, 0);
        let mut solve = calibrated(&generator, identity, SolveSettings::default());
        // The head turns 3° and the jaw opens 0.1 per frame.
        let frame = |k: u32| {
            let mut weights = Weights::NEUTRAL;
            weights[Blendshape::JawOpen] = 0.2 + 0.1 * k as f32;
            let pose = HeadPose::from_degrees(3.0 * k as f32, -1.5 * k as f32, 0.5 * k as f32);
            (weights, pose, face(&generator, identity, weights, pose))
        };
        for k in 0..3 {
            solve.map(f64::from(k) / 30.0, &frame(k).2);
        }
        let (weights, pose, landmarks) = frame(3);
        let (t_s, previous) = solve.previous.clone().unwrap();
        let start = solve.clone().predict(0.1, t_s, previous.clone());
        assert!(angle_deg(&start, &pose) < 0.1 * angle_deg(&previous, &pose), "{start:?}");
        // One Gauss–Newton step from each start: the prediction's lands closer to the optimum.
        let optimum = optimum(&solve, &landmarks, start.clone());
        let one_step = |from: Estimate| distance(&solve.clone().solve_from(&landmarks, from, 1).1, &optimum);
        let (weights_predicted, degrees_predicted) = one_step(start);
        let (weights_previous, degrees_previous) = one_step(previous);
        assert!(weights_predicted < 0.5 * weights_previous, "{weights_predicted} vs {weights_previous}");
        assert!(degrees_predicted < 0.5 * degrees_previous, "{degrees_predicted}° vs {degrees_previous}°");
        // And `map` takes the predicted start to the optimum.
        let mapped = solve.map(0.1, &landmarks);
        assert!((mapped.weights[Blendshape::JawOpen] - weights[Blendshape::JawOpen]).abs() < 0.02);
        let (weights_off, degrees_off) = distance(&solve.previous.clone().unwrap().1, &optimum);
        assert!(weights_off < 2e-3 && degrees_off < 2e-3, "{weights_off} {degrees_off}°");
    }

    #[test]
    fn the_prediction_extrapolates_pose_and_weights_and_clamps_weights_to_their_bounds() {
        let generator = bundled();
        let mut solve = calibrated(&generator, Identity::NEUTRAL, SolveSettings::default());
        let jaw = solve.shapes.iter().position(|&s| s == Blendshape::JawOpen).unwrap();
        let estimate = |yaw_deg: f64, x_jaw: f64| {
            let mut est = solve.calibrated.clone();
            est.rotation = DQuat::from_rotation_y(yaw_deg.to_radians()) * est.rotation;
            est.translation.x += yaw_deg * 1e-3;
            est.x[jaw] = x_jaw;
            est
        };
        let (first, second, expected) = (estimate(0.0, 0.6), estimate(2.0, 0.9), estimate(4.0, 1.0));
        solve.earlier = Some((0.0, first));
        let start = solve.predict(2.0, 1.0, second.clone());
        assert!(start.rotation.angle_between(expected.rotation) < 1e-9);
        assert!((start.translation - expected.translation).length() < 1e-12);
        assert_eq!(start.x[jaw], 1.0, "0.9 + 0.3 clamps to the upper bound");
        assert_eq!(solve.earlier, Some((1.0, second)));
    }
}
