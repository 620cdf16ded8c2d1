//! The seed mapper on the generator's own output (its synthetic test head, which has JawOpen,
//! EyeBlink_L and MouthSmile_R): one-sided shapes come back on the subject's side they were made on,
//! and head pose signs agree end to end.

mod face_support;

use yanimoji::face::FaceParams;
use yanimoji::mapper::features::measure;
use yanimoji::mapper::{Calibration, MapperOutput, Profile, Seed, Smoothing};
use yanimoji::{Blendshape as B, HeadPose, Landmarks, Weights};

fn sample(weights: Weights, pose: HeadPose) -> Landmarks {
    let generator = face_support::generator();
    generator.generate(&FaceParams { weights, pose, ..FaceParams::default() }).unwrap().landmarks
}

fn mapped(weights: Weights, pose: HeadPose) -> MapperOutput {
    let neutral = sample(Weights::NEUTRAL, HeadPose::FRONTAL);
    let lead_in: Vec<_> = (0..30).map(|i| (i as f64 / 30.0, neutral)).collect();
    let calibration = Calibration::from_lead_in(lead_in.iter().map(|(t, l)| (*t, l))).unwrap().calibration;
    let seed = Seed::new(&Profile::default(), &calibration, &Smoothing::None).unwrap();
    seed.map_features(&measure(&sample(weights, pose)))
}

#[test]
fn one_sided_shapes_come_back_on_their_side() {
    let blink = mapped(Weights::NEUTRAL.with(B::EyeBlinkL, 1.0), HeadPose::FRONTAL).weights;
    assert!(blink[B::EyeBlinkL] > 0.4, "{blink:?}");
    assert_eq!(blink[B::EyeBlinkR], 0.0, "{blink:?}");
    let smile = mapped(Weights::NEUTRAL.with(B::MouthSmileR, 1.0), HeadPose::FRONTAL).weights;
    assert!(smile[B::MouthSmileR] > 0.2, "{smile:?}");
    assert_eq!(smile[B::MouthSmileL], 0.0, "{smile:?}");
    let (half, full) = (
        mapped(Weights::NEUTRAL.with(B::JawOpen, 0.5), HeadPose::FRONTAL).weights[B::JawOpen],
        mapped(Weights::NEUTRAL.with(B::JawOpen, 1.0), HeadPose::FRONTAL).weights[B::JawOpen],
    );
    assert!(half > 0.0 && full > half, "JawOpen 0.5 → {half}, 1.0 → {full}");
}

#[test]
fn head_pose_signs_agree_with_the_generator() {
    let pose = |yaw, pitch, roll| mapped(Weights::NEUTRAL, HeadPose::from_degrees(yaw, pitch, roll)).pose;
    assert!(pose(15.0, 0.0, 0.0).yaw > 5.0, "{:?}", pose(15.0, 0.0, 0.0));
    assert!(pose(-15.0, 0.0, 0.0).yaw < -5.0);
    assert!(pose(0.0, 10.0, 0.0).pitch > 2.0, "{:?}", pose(0.0, 10.0, 0.0));
    assert!(pose(0.0, -10.0, 0.0).pitch < -2.0);
    let rolled = pose(0.0, 0.0, 10.0);
    assert!((rolled.roll - 10.0).abs() < 1.0, "{rolled:?}");
}
