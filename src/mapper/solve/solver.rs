//! The `Solve` mapper: fits every frame's pose and bounded weights to its landmarks against the
//! calibrated face, warm-started from the last two frames and re-solved cold when that start fails.

use std::sync::Arc;

use glam::DQuat;

use super::basis::LinearBasis;
use super::calibration::SolveCalibration;
use super::detector::DetectorProfile;
use super::estimate::to_head_pose;
use super::face_basis::{expression_basis, rigid_face, rigid_landmark_weights};
use super::gauss_newton::{fit, penalty, Estimate, Iterations, Projector, Workspace};
use super::settings::SolveSettings;
use crate::avatar::Avatar;
use crate::blendshape::{Blendshape, Weights};
use crate::camera::Camera;
use crate::landmark_model::{Identity, LandmarkModel, ModelError};
use crate::landmarks::Landmarks;
use crate::mapper::{Mapper, MapperOutput};

/// The model-based mapper.
#[derive(Clone, Debug)]
pub struct Solve {
    pub(super) model: LandmarkModel,
    pub(super) camera: Camera,
    pub(super) projector: Projector,
    pub(super) settings: SolveSettings,
    pub(super) landmark_weights: [f64; 68],
    pub(super) basis: LinearBasis,
    /// The basis's neutral anchors alone: the rigid face a cold start aligns first.
    pub(super) rigid: LinearBasis,
    /// `landmark_weights` on the landmarks no expression moves, zero elsewhere: what the rigid
    /// alignment fits.
    pub(super) rigid_weights: [f64; 68],
    pub(super) shapes: Vec<Blendshape>,
    pub(super) calibrated: Estimate,
    /// The last frame's time (seconds), estimate and weighted squared residual (px²).
    pub(super) previous: Option<(f64, Estimate, f64)>,
    /// The frame before it, for a constant-velocity start.
    pub(super) earlier: Option<(f64, Estimate)>,
    pub(super) work: Workspace,
    pub(super) calibration: Option<SolveCalibration>,
    /// Warm frames re-solved cold, and of those the ones where the cold fit was kept.
    pub(super) restarts: (u64, u64),
    /// How the landmark detector sees this avatar, when the points come from one.
    pub(super) profile: Option<Arc<DetectorProfile>>,
}

impl Solve {
    /// A solver for the landmark model `model` seen through `camera`, uncalibrated (neutral
    /// identity).
    #[must_use]
    pub fn new(model: LandmarkModel, camera: &Camera, settings: SolveSettings) -> Self {
        Self::build(model, camera, settings, None)
    }

    /// A solver for `avatar`'s landmark model (see [`LandmarkModel::from_avatar`]) seen through
    /// `camera`, uncalibrated.
    ///
    /// # Errors
    /// The avatar has no landmark anchors.
    ///
    /// # Example
    /// ```
    /// use yanimoji::{avatar, Camera, Mapper, Solve, SolveSettings};
    /// let avatar = avatar::load(std::path::Path::new(avatar::BUNDLED_PATH))?;
    /// let camera = Camera::look_at(glam::Vec3::new(0.0, 1.6, 0.6), glam::Vec3::new(0.0, 1.6, 0.0), glam::Vec3::Y, 50.0, 640, 480);
    /// let solve = Solve::from_avatar(&avatar, &camera, SolveSettings::default())?;
    /// assert!(solve.calibration().is_none());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn from_avatar(
        avatar: &Avatar,
        camera: &Camera,
        settings: SolveSettings,
    ) -> Result<Self, ModelError> {
        Ok(Self::new(LandmarkModel::from_avatar(avatar)?, camera, settings))
    }

    /// A solver for points from the detector `profile` describes: the bases as that detector sees
    /// the avatar, each landmark weighted by the inverse variance of its point.
    ///
    /// # Errors
    /// The profile was measured on another avatar.
    pub fn with_detector_profile(
        model: LandmarkModel,
        camera: &Camera,
        settings: SolveSettings,
        profile: Arc<DetectorProfile>,
    ) -> Result<Self, String> {
        let here = model.fingerprint();
        if profile.avatar != here {
            return Err(format!(
                "the detector profile was measured on another avatar (landmark model {}, this avatar's is {here})",
                profile.avatar
            ));
        }
        Ok(Self::build(model, camera, settings, Some(profile)))
    }

    fn build(
        model: LandmarkModel,
        camera: &Camera,
        settings: SolveSettings,
        profile: Option<Arc<DetectorProfile>>,
    ) -> Self {
        let mut landmark_weights = profile.as_ref().map_or([1.0; 68], |p| p.landmark_weights());
        for (i, w) in landmark_weights.iter_mut().enumerate().take(17) {
            if i != 8 {
                *w *= settings.jaw_outline_weight;
            }
        }
        let (basis, shapes) = expression_basis(&model, &Identity::NEUTRAL, &settings, profile.as_deref());
        let calibrated = Estimate::initial(&basis);
        let rigid = rigid_face(&basis);
        let rigid_weights = rigid_landmark_weights(&basis, &landmark_weights);
        Self {
            model,
            camera: *camera,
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
            restarts: (0, 0),
            profile,
        }
    }

    /// The blendshapes the solver holds at 0 whatever the landmarks: those that move no anchor,
    /// and with a detector profile those the detector does not see move (its `U` class).
    #[must_use]
    pub fn held_shapes(&self) -> Vec<Blendshape> {
        Blendshape::ALL.into_iter().filter(|b| !self.shapes.contains(b)).collect()
    }

    /// The detector profile, if the solver has one.
    #[must_use]
    pub fn detector_profile(&self) -> Option<&DetectorProfile> {
        self.profile.as_deref()
    }

    /// The calibration result, once [`Solve::calibrate`] or [`Solve::restore`] ran.
    #[must_use]
    pub fn calibration(&self) -> Option<&SolveCalibration> {
        self.calibration.as_ref()
    }

    /// The camera the solver projects through.
    #[must_use]
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The landmark model the solver fits.
    #[must_use]
    pub fn model(&self) -> &LandmarkModel {
        &self.model
    }

    /// The settings it was built with.
    #[must_use]
    pub fn settings(&self) -> &SolveSettings {
        &self.settings
    }

    /// Warm-started frames whose fit looked like a failed start and were re-solved cold, and how
    /// many of those kept the cold fit.
    #[must_use]
    pub fn restarts(&self) -> (u64, u64) {
        self.restarts
    }

    /// Fits one frame, starting from `start`: the output, the estimate and its cost (the
    /// residual's and the priors').
    pub(super) fn solve_from(
        &mut self,
        landmarks: &Landmarks,
        mut start: Estimate,
        steps: u32,
    ) -> (MapperOutput, Estimate, f64) {
        let observed = landmarks.points().map(|p| p.as_dvec2());
        let cost = fit(
            &self.basis,
            &self.projector,
            &observed,
            &self.landmark_weights,
            &mut start,
            Iterations::free(steps, self.settings.tolerance),
            &mut self.work,
        );
        let mut weights = Weights::NEUTRAL;
        for (shape, &x) in self.shapes.iter().zip(&start.x) {
            weights[*shape] = x as f32;
        }
        (MapperOutput { weights, pose: to_head_pose(start.rotation, start.translation) }, start, cost)
    }

    /// The calibrated estimate with its pose re-fitted rigidly (neutral expression) to `landmarks`:
    /// Gauss–Newton from the calibrated pose otherwise spends its first steps letting the weights
    /// absorb a head turn (up to 20° in the bench), then undoing it. Two pose-only steps (6×6
    /// systems, no weight columns) took a cold frame from 4.8 full steps to 3.3. They fit only the
    /// landmarks no expression moves (see [`rigid_landmark_weights`]): a fifth of the work per
    /// step, and an open mouth no longer tilts the start.
    pub(super) fn cold_start(&mut self, landmarks: &Landmarks) -> Estimate {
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
            Iterations::free(self.settings.rigid_steps, self.settings.tolerance),
            &mut self.work,
        );
        Estimate { rotation: pose.rotation, translation: pose.translation, x: self.calibrated.x.clone() }
    }

    /// Fits one frame cold: the output, the estimate and its cost.
    pub(super) fn solve_cold(&mut self, landmarks: &Landmarks) -> (MapperOutput, Estimate, f64) {
        let start = self.cold_start(landmarks);
        let steps = self.settings.cold_steps;
        self.solve_from(landmarks, start, steps)
    }

    /// Fits one frame on its own, from the calibrated pose (rigidly re-aligned) and neutral weights.
    pub fn solve_single(&mut self, landmarks: &Landmarks) -> MapperOutput {
        self.solve_cold(landmarks).0
    }
}

impl Mapper for Solve {
    /// Warm-starts from the previous frames; a warm fit that does not converge or whose residual
    /// jumps (see [`SolveSettings::jump_ratio`]) is re-solved cold and the lower cost kept.
    /// Without the check a jump between independent frames left the warm start in the wrong
    /// minimum: at ±25°, 0.049 MAE against 0.007 cold.
    fn map(&mut self, t_s: f64, landmarks: &Landmarks) -> MapperOutput {
        let fitted = match self.previous.take() {
            Some((previous_t_s, previous, previous_residual)) => {
                let start = self.predict(t_s, previous_t_s, previous);
                let steps = self.settings.warm_steps;
                let warm = self.solve_from(landmarks, start, steps);
                let residual = warm.2 - penalty(&self.basis, &warm.1.x);
                let jumped =
                    residual > self.settings.jump_ratio * previous_residual + self.settings.jump_floor_px2;
                if jumped || !self.work.converged {
                    let cold = self.solve_cold(landmarks);
                    self.restarts.0 += 1;
                    if cold.2 < warm.2 {
                        self.restarts.1 += 1;
                        // The velocity across a jump means nothing.
                        self.earlier = None;
                        cold
                    } else {
                        warm
                    }
                } else {
                    warm
                }
            }
            None => self.solve_cold(landmarks),
        };
        let (output, estimate, cost) = fitted;
        let residual = cost - penalty(&self.basis, &estimate.x);
        self.previous = Some((t_s, estimate, residual));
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
    pub(super) fn predict(&mut self, t_s: f64, previous_t_s: f64, previous: Estimate) -> Estimate {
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
