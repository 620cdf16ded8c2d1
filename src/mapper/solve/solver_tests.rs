//! Tests of the solver's cold start, warm start and prediction on the bundled avatar.

use glam::DQuat;

use super::gauss_newton::Estimate;
use super::settings::SolveSettings;
use super::solver::Solve;
use crate::blendshape::{Blendshape, Weights};
use crate::face::{FaceParams, Generator};
use crate::landmark_model::Identity;
use crate::landmarks::Landmarks;
use crate::mapper::Mapper;
use crate::pose::HeadPose;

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
    let mut solve = Solve::new(generator.model().landmarks().clone(), generator.camera(), settings);
    solve.calibrate(&lead_in);
    solve
}

fn face(generator: &Generator, identity: Identity, weights: Weights, pose: HeadPose) -> Landmarks {
    generator.generate(&FaceParams { weights, pose, identity, ..FaceParams::default() }).unwrap().landmarks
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
    let (output, estimate, _) =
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
    let (t_s, previous, _) = solve.previous.clone().unwrap();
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

#[test]
fn independent_frames_in_one_run_score_as_well_as_one_by_one() {
    // Random expressions and poses within ±25°: every frame a jump from the last.
    let generator = bundled();
    let identity = Identity::random(2, 1);
    let mut solve = calibrated(&generator, identity, SolveSettings::default());
    let mut alone = solve.clone();
    let (mut warm_error, mut cold_error) = (0.0, 0.0);
    for i in 0..80_u64 {
        let u = |k: u64| ((i * 7919 + k * 104_729) % 1000) as f32 / 500.0 - 1.0;
        let pose = HeadPose::from_degrees(25.0 * u(0), 25.0 * u(1), 10.0 * u(2));
        let weights = crate::face::RandomExpression::default().draw(3, i);
        let landmarks = face(&generator, identity, weights, pose);
        let error = |out: crate::mapper::MapperOutput| {
            Blendshape::ALL.iter().map(|&b| f64::from((out.weights[b] - weights[b]).abs())).sum::<f64>()
                / 51.0
        };
        warm_error += error(solve.map(i as f64 / 30.0, &landmarks)) / 80.0;
        cold_error += error(alone.solve_single(&landmarks)) / 80.0;
    }
    // Measured: 0.013962 in one run and one by one; 0.0145 with a cost-only restart rule.
    assert!(warm_error <= cold_error + 1e-4, "in one run {warm_error}, one by one {cold_error}");
    let (restarted, kept) = solve.restarts();
    assert!(kept > 10 && restarted < 80, "{restarted} restarts, {kept} kept");
}

#[test]
fn a_smooth_sequence_rarely_restarts() {
    let generator = bundled();
    let identity = Identity::random(2, 0);
    let mut solve = calibrated(&generator, identity, SolveSettings::default());
    let sequence =
        crate::face::Sequence::new(crate::face::SequenceSpec { frames: 150, seed: 4, ..Default::default() })
            .unwrap();
    for f in sequence.frames() {
        solve.map(f.t_s, &face(&generator, identity, f.weights, f.pose));
    }
    let (restarted, _) = solve.restarts();
    assert!(restarted <= 3, "{restarted} of 150 frames re-solved cold");
}

#[test]
fn a_shape_the_detector_does_not_see_move_is_held_at_zero_and_listed() {
    let generator = bundled();
    let model = generator.model().landmarks().clone();
    let profile = super::DetectorProfile::shipped();
    let build = |profile: super::DetectorProfile| {
        Solve::with_detector_profile(
            model.clone(),
            generator.camera(),
            SolveSettings::detected(),
            std::sync::Arc::new(profile),
        )
        .expect("the bundled avatar's profile")
    };
    // The shipped profile sees every shape the anchors show move: only the gaze shapes, which
    // move no anchor, are held.
    let gaze = [Blendshape::EyeInL, Blendshape::EyeInR, Blendshape::EyeOutL, Blendshape::EyeOutR];
    assert_eq!(build(profile.clone()).held_shapes(), gaze);
    // A detector whose points do not follow JawFwd (its correction cancels the anchors' motion
    // down to 0.001 IOD): the solver holds it too, and reads 0 where the anchors move with it.
    let mut blind = profile;
    let raw = model.anchor_deltas(Blendshape::JawFwd);
    for (shape, correction) in &mut blind.shapes {
        if *shape == Blendshape::JawFwd {
            *correction = std::array::from_fn(|i| -raw[i].as_dvec3() * 0.99);
        }
    }
    let mut solve = build(blind);
    let held = solve.held_shapes();
    assert!(held.contains(&Blendshape::JawFwd) && held.len() == 5, "{held:?}");
    let lead_in: Vec<_> =
        (0..10).map(|_| face(&generator, Identity::NEUTRAL, Weights::NEUTRAL, HeadPose::default())).collect();
    solve.calibrate(&lead_in);
    let pushed = face(
        &generator,
        Identity::NEUTRAL,
        Weights::NEUTRAL.with(Blendshape::JawFwd, 1.0),
        HeadPose::default(),
    );
    assert_eq!(solve.solve_single(&pushed).weights[Blendshape::JawFwd], 0.0);
}

#[test]
fn a_profile_with_pose_terms_follows_a_detector_whose_points_drift_as_the_head_turns() {
    use glam::DVec3;
    let generator = bundled();
    let model = generator.model().landmarks().clone();
    // A stand-in detector: the anchors, with the eyes and the nose moved sideways in the head's
    // frame by 6 mm · sin(yaw).
    let drift: [DVec3; 68] =
        std::array::from_fn(
            |i| if (27..48).contains(&i) { DVec3::new(0.006, 0.0, 0.0) } else { DVec3::ZERO },
        );
    let detect = |pose: HeadPose| {
        let params = FaceParams { pose, ..FaceParams::default() };
        let world = generator.posed_anchors(&params);
        let sideways = f64::from(pose.yaw).to_radians().sin();
        let points = std::array::from_fn(|i| {
            let moved = world[i] + pose.rotation() * (drift[i] * sideways).as_vec3();
            generator.camera().project(moved).unwrap()
        });
        Landmarks::new(points).unwrap()
    };
    let plain = super::DetectorProfile {
        avatar: model.fingerprint(),
        detector: "stand-in".to_owned(),
        fit: "by hand".to_owned(),
        neutral_m: [DVec3::ZERO; 68],
        shapes: Vec::new(),
        pose_m: Vec::new(),
        sigma_iod: [0.01; 68],
        modes: Vec::new(),
    };
    let mut drifting = plain.clone();
    drifting.pose_m = vec![[DVec3::ZERO; 68]; super::POSE_FEATURES];
    drifting.pose_m[0] = drift;
    let lead_in: Vec<_> = (0..10).map(|_| detect(HeadPose::default())).collect();
    let mut errors = Vec::new();
    for profile in [plain, drifting] {
        let mut solve = Solve::with_detector_profile(
            model.clone(),
            generator.camera(),
            SolveSettings::detected(),
            profile.into(),
        )
        .expect("the bundled avatar's profile");
        solve.calibrate(&lead_in);
        let (mut pose_error, mut largest_weight) = (0.0_f64, 0.0_f32);
        for i in 0..20 {
            let pose =
                HeadPose::from_degrees(-25.0 + 2.5 * i as f32, 8.0 * ((i % 5) as f32 - 2.0) / 2.0, 0.0);
            let out = solve.solve_single(&detect(pose));
            pose_error += out.pose.rotation().angle_between(pose.rotation()).to_degrees() as f64 / 20.0;
            largest_weight = Blendshape::ALL.iter().map(|&b| out.weights[b]).fold(largest_weight, f32::max);
        }
        errors.push((pose_error, largest_weight));
    }
    let ((plain_pose, plain_weight), (pose, weight)) = (errors[0], errors[1]);
    assert!(
        pose < 0.05 && weight < 0.02,
        "with the pose terms: {pose}° of pose error, weights up to {weight}"
    );
    // Measured: 0.54° and weights up to 0.18 without them, 0.01° and 0 with them.
    assert!(
        plain_pose > 10.0 * pose && plain_weight > 0.1,
        "without: {plain_pose}°, weights up to {plain_weight}"
    );
}
