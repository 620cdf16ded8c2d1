//! Solve's calibration on the neutral lead-in (seed §2.3: the first second *is* the neutral face):
//! the face shape (identity), the head pose, and a per-landmark neutral offset, so that the lead-in
//! fits with every weight at 0 and everything after is measured against it.

use glam::{DMat3, DQuat, DVec2, DVec3};

use super::basis::LinearBasis;
use super::calibration::SolveCalibration;
use super::estimate::to_head_pose;
use super::face_basis::{expression_basis, identity_basis, rigid_face, rigid_landmark_weights};
use super::gauss_newton::{fit, Estimate, Iterations, Projector};
use super::solver::Solve;
use crate::landmark_model::Identity;
use crate::landmarks::Landmarks;
use crate::pose::HeadPose;

impl Solve {
    /// Calibrates on neutral frames: identity and pose by Gauss–Newton on their mean (the
    /// identity under the generator's Gaussian prior; the rotation held facing the camera when
    /// [`SolveSettings::lead_in_faces_camera`](super::SolveSettings::lead_in_faces_camera)), then
    /// the neutral offsets that take the remaining residual, and rebuilds the expression basis on
    /// both.
    ///
    /// # Panics
    /// Never: an empty `frames` calibrates on a zero frame.
    pub fn calibrate(&mut self, frames: &[Landmarks]) -> SolveCalibration {
        let mean = mean_points(frames);
        let (est, cost) = self.fit_face(&mean, self.settings.lead_in_faces_camera);
        let identity =
            Identity::from_array(est.x.iter().map(|&x| x as f32).collect::<Vec<_>>().try_into().expect("7"));
        let (basis, shapes) =
            expression_basis(&self.model, &identity, &self.settings, self.profile.as_deref());
        let neutral = Estimate {
            rotation: est.rotation,
            translation: est.translation,
            x: vec![0.0; basis.columns.len()],
        };
        let mut read = neutral.clone();
        fit(
            &basis,
            &self.projector,
            &mean,
            &self.landmark_weights,
            &mut read,
            Iterations {
                hold_rotation: self.settings.lead_in_faces_camera,
                ..Iterations::free(30, self.settings.tolerance)
            },
            &mut self.work,
        );
        let expression = shapes.iter().zip(&read.x).map(|(&s, &x)| (s, x)).max_by(|a, b| a.1.total_cmp(&b.1));
        let total_weight: f64 = self.landmark_weights.iter().sum();
        let calibration = SolveCalibration {
            identity,
            rotation: est.rotation,
            translation: est.translation,
            neutral_offsets_m: lateral_offsets(&basis, &self.projector, &neutral, &mean),
            rms_residual_px: (cost / total_weight).sqrt(),
            frames: frames.len(),
            expression,
        };
        self.restore(&calibration);
        calibration
    }

    /// The lead-in's head pose as the points alone say, its rotation estimated with the face
    /// even where [`SolveSettings::lead_in_faces_camera`](super::SolveSettings::lead_in_faces_camera)
    /// makes calibration take it as facing the camera: how far a lead-in taken as the reference
    /// pose looks turned. Leaves the calibration as it is.
    pub fn estimated_lead_in_pose(&mut self, frames: &[Landmarks]) -> HeadPose {
        let (est, _) = self.fit_face(&mean_points(frames), false);
        to_head_pose(est.rotation, est.translation)
    }

    /// Identity and pose by Gauss–Newton on `mean`, from a start turned to the camera (the
    /// rotation held there when `hold_rotation`), and the final cost.
    fn fit_face(&mut self, mean: &[DVec2; 68], hold_rotation: bool) -> (Estimate, f64) {
        let identity_basis = identity_basis(&self.model, self.profile.as_deref());
        let mut est = Estimate::initial(&identity_basis);
        (est.rotation, est.translation) = initial_pose(&identity_basis, &self.projector, mean);
        let cost = fit(
            &identity_basis,
            &self.projector,
            mean,
            &self.landmark_weights,
            &mut est,
            Iterations { hold_rotation, ..Iterations::free(60, 1e-9) },
            &mut self.work,
        );
        (est, cost)
    }

    /// Takes `calibration` (from [`Solve::calibrate`], here or in an earlier run): the identity's
    /// expression basis with the neutral offsets added, and the lead-in's pose as the cold start.
    pub fn restore(&mut self, calibration: &SolveCalibration) {
        let (mut basis, shapes) =
            expression_basis(&self.model, &calibration.identity, &self.settings, self.profile.as_deref());
        for (anchor, offset) in basis.neutral.iter_mut().zip(&calibration.neutral_offsets_m) {
            *anchor += *offset;
        }
        self.rigid = rigid_face(&basis);
        self.rigid_weights = rigid_landmark_weights(&basis, &self.landmark_weights);
        self.calibrated = Estimate {
            rotation: calibration.rotation,
            translation: calibration.translation,
            x: vec![0.0; basis.columns.len()],
        };
        self.basis = basis;
        self.shapes = shapes;
        self.calibration = Some(calibration.clone());
        crate::mapper::Mapper::reset(self);
    }
}

fn mean_points(frames: &[Landmarks]) -> [DVec2; 68] {
    let count = frames.len().max(1) as f64;
    let mut mean = [DVec2::ZERO; 68];
    for frame in frames {
        for (m, p) in mean.iter_mut().zip(frame.points()) {
            *m += p.as_dvec2() / count;
        }
    }
    mean
}

/// A start for calibration from the points alone, for any camera: the face turned to the camera,
/// at the depth where the neutral anchors' spread matches the points' spread, on the ray through
/// the points' centroid. From a fixed start a face far from the generator's framing (another focal
/// length or image size) cost calibration many steps or the right minimum.
fn initial_pose(basis: &LinearBasis, projector: &Projector, observed: &[DVec2; 68]) -> (DQuat, DVec3) {
    let world_from_camera = projector.world_from_camera();
    let rotation = DQuat::from_mat3(&world_from_camera).normalize();
    let camera_from_model = world_from_camera.transpose() * DMat3::from_quat(rotation);
    let local: Vec<DVec3> = basis.neutral.iter().map(|&a| camera_from_model * (a - basis.pivot)).collect();
    let centre = local.iter().copied().sum::<DVec3>() / 68.0;
    let seen = observed.iter().copied().sum::<DVec2>() / 68.0;
    let spread_m = (local.iter().map(|c| (c.truncate() - centre.truncate()).length_squared()).sum::<f64>()
        / 68.0)
        .sqrt();
    let spread_px = (observed.iter().map(|p| (*p - seen).length_squared()).sum::<f64>() / 68.0).sqrt();
    let (focal, principal) = projector.intrinsics();
    let depth = focal * spread_m / spread_px.max(1e-9);
    let centroid =
        DVec3::new((seen.x - principal.x) * depth / focal, -(seen.y - principal.y) * depth / focal, -depth);
    let pivot_world = projector.camera_to_world(centroid - centre);
    (rotation, pivot_world - basis.pivot)
}

/// Per landmark, the model-space displacement in the image plane that moves the projected anchor
/// of `est` onto the observed point: an offset of the face at rest, carried by the head.
fn lateral_offsets(
    basis: &LinearBasis,
    projector: &Projector,
    est: &Estimate,
    observed: &[DVec2; 68],
) -> [DVec3; 68] {
    let view = projector.view(basis, est);
    let model_from_camera = view.camera_from_model.transpose();
    let anchors = basis.anchors_at(&est.x, est.rotation);
    std::array::from_fn(|i| {
        let camera = view.camera_from_model * (anchors[i] - basis.pivot) + view.origin;
        let (uv, slope) = projector.project_camera(camera);
        let r = observed[i] - uv;
        // At a fixed depth a pinhole point moves `across` pixels per metre, x right and y up.
        model_from_camera * DVec3::new(r.x / slope.across, -r.y / slope.across, 0.0)
    })
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::*;
    use crate::blendshape::Weights;
    use crate::face::{FaceParams, Generator};
    use crate::mapper::solve::SolveSettings;
    use crate::pose::HeadPose;

    fn bundled() -> Generator {
        let avatar =
            crate::avatar::load(std::path::Path::new(crate::avatar::BUNDLED_PATH)).expect("bundled avatar");
        Generator::from_avatar(&avatar).expect("anchors")
    }

    /// A neutral lead-in whose points sit off the anchors by a fixed few pixels each, as a
    /// detector's do on a face at rest.
    fn offset_lead_in(generator: &Generator, identity: Identity) -> Vec<Landmarks> {
        let shift = |i: usize| Vec2::new(((i * 7) % 5) as f32 - 2.0, ((i * 3) % 7) as f32 * 0.8 - 2.4);
        (0..30)
            .map(|k| {
                let params = FaceParams { identity, sample: k, ..FaceParams::default() };
                generator.generate(&params).unwrap().landmarks.map(|i, p| p + shift(i)).unwrap()
            })
            .collect()
    }

    #[test]
    fn the_neutral_offsets_make_the_lead_in_fit_with_every_weight_at_zero() {
        let generator = bundled();
        let lead_in = offset_lead_in(&generator, Identity::random(4, 1));
        let mut plain =
            Solve::new(generator.model().landmarks().clone(), generator.camera(), SolveSettings::default());
        let mut offset = plain.clone();
        let calibration = offset.calibrate(&lead_in);
        // Without the offsets the same identity and pose read the shifts as expressions.
        let identity_only = SolveCalibration { neutral_offsets_m: [DVec3::ZERO; 68], ..calibration.clone() };
        plain.restore(&identity_only);
        let strongest = |w: Weights| w.as_array().iter().copied().fold(0.0, f32::max);
        assert!(strongest(plain.solve_single(&lead_in[0]).weights) > 0.2);
        for frame in &lead_in {
            let out = offset.solve_single(frame);
            assert!(strongest(out.weights) < 1e-3, "{:?}", out.weights);
            let angle = out.pose.rotation_gap_rad(&calibration.pose());
            assert!(angle < 1e-4, "{angle} rad");
        }
        // The offsets lie in the lead-in's image plane (the generator's camera looks down −Z).
        let to_world = DMat3::from_quat(calibration.rotation);
        assert!(calibration.neutral_offsets_m.iter().all(|&o| (to_world * o).z.abs() < 1e-12));
    }

    #[test]
    fn a_generated_neutral_lead_in_reads_neutral_and_needs_almost_no_offset() {
        let generator = bundled();
        let lead_in: Vec<_> = (0..30)
            .map(|k| {
                let params =
                    FaceParams { identity: Identity::random(4, 2), sample: k, ..FaceParams::default() };
                generator.generate(&params).unwrap().landmarks
            })
            .collect();
        let mut solve =
            Solve::new(generator.model().landmarks().clone(), generator.camera(), SolveSettings::default());
        let calibration = solve.calibrate(&lead_in);
        assert!(calibration.not_neutral().is_none(), "{:?}", calibration.expression);
        let largest = calibration.neutral_offsets_m.iter().map(|o| o.length()).fold(0.0, f64::max);
        assert!(largest < 5e-4, "{largest} m");
    }

    #[test]
    fn a_lead_in_taken_as_facing_the_camera_is_the_reference_pose_of_every_later_frame() {
        // A stand-in detector that sees every head tipped 4° further down than it is. The neutral
        // offsets lie in the lead-in's image plane, so they cannot carry all of a tipped face's
        // shape: some of the 4° comes back as the head turns.
        let generator = bundled();
        let identity = Identity::random(4, 3);
        let seen = |pose: HeadPose, k: u64| {
            let tipped = HeadPose { pitch: pose.pitch + 4.0, ..pose };
            generator.generate(&FaceParams { identity, pose: tipped, sample: k, ..FaceParams::default() })
        };
        let lead_in: Vec<_> = (0..10).map(|k| seen(HeadPose::FRONTAL, k).unwrap().landmarks).collect();
        let poses = [(15.0, -10.0, 3.0), (-20.0, 8.0, -4.0), (5.0, 15.0, 0.0), (-10.0, -12.0, 6.0)]
            .map(|(yaw, pitch, roll)| HeadPose::from_degrees(yaw, pitch, roll));
        let read = |faces_camera: bool| {
            let settings = SolveSettings { lead_in_faces_camera: faces_camera, ..SolveSettings::default() };
            let mut solve = Solve::new(generator.model().landmarks().clone(), generator.camera(), settings);
            let calibration = solve.calibrate(&lead_in);
            let errors: Vec<f32> = poses
                .iter()
                .map(|&pose| {
                    let out = solve.solve_single(&seen(pose, 99).unwrap().landmarks);
                    out.pose.rotation_gap_rad(&pose).to_degrees()
                })
                .collect();
            (calibration.pose(), errors)
        };
        let (estimated, free_errors) = read(false);
        assert!((estimated.pitch - 4.0).abs() < 0.2, "{estimated:?}");
        assert!(free_errors.iter().all(|&e| e > 3.5), "{free_errors:?}");
        let (reference, errors) = read(true);
        assert!(reference.rotation_gap_rad(&HeadPose::FRONTAL) < 1e-9, "{reference:?}");
        assert!(errors.iter().all(|&e| e < 1.5), "{errors:?}");
        // How turned the reference looks is still known, for a warning.
        let settings = SolveSettings { lead_in_faces_camera: true, ..SolveSettings::default() };
        let mut solve = Solve::new(generator.model().landmarks().clone(), generator.camera(), settings);
        let calibration = solve.calibrate(&lead_in);
        let turn = solve.estimated_lead_in_pose(&lead_in);
        assert!((turn.pitch - 4.0).abs() < 0.2, "{turn:?}");
        assert_eq!(solve.calibration.as_ref(), Some(&calibration), "the estimate leaves the calibration");
    }

    #[test]
    fn calibration_starts_from_the_points_for_any_camera() {
        // A 1920x1080 camera with a 1400 px focal length, 1.1 m away and turned 20 degrees.
        let generator = bundled();
        let eye = glam::Vec3::new(0.35, 0.05, 1.0);
        let camera = crate::camera::Camera::look_at(eye, glam::Vec3::ZERO, glam::Vec3::Y, 42.0, 1920, 1080);
        let camera = crate::camera::Camera { focal_px: 1400.0, ..camera };
        let truth = crate::pose::HeadPose::from_degrees(20.0, 0.0, 0.0);
        let lead_in: Vec<_> = (0..5)
            .map(|k| {
                let params =
                    FaceParams { pose: truth, camera: Some(camera), sample: k, ..FaceParams::default() };
                generator.generate(&params).unwrap().landmarks
            })
            .collect();
        let mut solve = Solve::new(generator.model().landmarks().clone(), &camera, SolveSettings::default());
        let calibration = solve.calibrate(&lead_in);
        let degrees = calibration.pose().rotation().angle_between(truth.rotation()).to_degrees();
        assert!(degrees < 0.05 && calibration.rms_residual_px < 0.5, "{degrees}° {calibration:?}");
    }
}
