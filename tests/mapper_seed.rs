//! The seed mapper on a hand-made face: each rule reacts to the motion it reads, on the right side,
//! the exclusion and bindings hold, and the head-rotation signs follow the README.

mod mapper_common;

use glam::Vec3;
use mapper_common as face;
use yanimoji::blendshape::Blendshape as B;
use yanimoji::landmarks::Landmarks;
use yanimoji::mapper::profile::{role, Role};
use yanimoji::mapper::{MapperOutput, Profile, Seed, Smoothing};

fn seed() -> Seed {
    Seed::new(&Profile::default(), &face::calibration(), &Smoothing::None).unwrap()
}

fn map(points: &[Vec3; 68]) -> MapperOutput {
    seed().map_features(&yanimoji::mapper::features::measure(&face::project(points, 0.0, 0.0, 0.0)))
}

fn map_landmarks(lm: &Landmarks) -> MapperOutput {
    seed().map_features(&yanimoji::mapper::features::measure(lm))
}

#[test]
fn the_calibrated_neutral_face_maps_to_neutral() {
    let out = map(&face::neutral());
    for (shape, w) in out.weights.iter() {
        assert_eq!(w, 0.0, "{shape}");
    }
    assert!(out.pose.yaw.abs() < 1e-3 && out.pose.pitch.abs() < 1e-3 && out.pose.roll.abs() < 1e-3);
}

#[test]
fn opening_the_mouth_raises_jaw_open_monotonically_and_nothing_lateral() {
    let neutral = face::neutral();
    let jaw = |amount| map(&face::jaw_open(&neutral, amount)).weights;
    let (small, medium, large) = (jaw(8.0), jaw(16.0), jaw(30.0));
    assert!(small[B::JawOpen] > 0.0, "{small:?}");
    assert!(small[B::JawOpen] < medium[B::JawOpen] && medium[B::JawOpen] < large[B::JawOpen]);
    assert!(large[B::JawOpen] > 0.8, "{large:?}");
    for side in [B::MouthSmileL, B::MouthSmileR, B::JawLeft, B::JawRight, B::MouthLeft, B::MouthRight] {
        assert_eq!(large[side], 0.0, "{side} from a symmetric jaw opening");
    }
}

#[test]
fn widening_and_raising_corner_54_smiles_the_subjects_left_only() {
    // Corner 54 is image-right, the subject's LEFT: MouthSmile_L.
    let out = map(&face::corner_image_right(&face::neutral(), 6.0, 3.0)).weights;
    assert!(out[B::MouthSmileL] > 0.3, "{out:?}");
    assert_eq!(out[B::MouthSmileR], 0.0);
    assert_eq!(out[B::MouthLeft], 0.0, "a one-sided smile is not a mouth shift");
    // And the mirror image: corner 48 drives MouthSmile_R.
    let out = map(&face::corner_image_left(&face::neutral(), 6.0, 3.0)).weights;
    assert!(out[B::MouthSmileR] > 0.3, "{out:?}");
    assert_eq!(out[B::MouthSmileL], 0.0);
}

#[test]
fn a_dropped_corner_frowns_unless_that_side_smiles() {
    let neutral = face::neutral();
    let drop = face::corner_image_right(&neutral, 0.0, -5.0);
    let out = map(&drop).weights;
    assert!(out[B::MouthFrownL] > 0.3, "{out:?}");
    assert_eq!(out[B::MouthSmileL], 0.0);
    assert_eq!(out[B::MouthFrownR], 0.0, "the other corner did not move");
    // The same drop with a wide mouth: the seed as written detects a smile, so frown is not valid
    // (§3.6 exclusion); our smile gate reads a widening whose corner drops as no smile, so it frowns.
    let wide_drop = face::corner_image_right(&neutral, 6.0, -5.0);
    let strict = seed().strict();
    let out = strict
        .map_features(&yanimoji::mapper::features::measure(&face::project(&wide_drop, 0.0, 0.0, 0.0)))
        .weights;
    assert!(out[B::MouthSmileL] > 0.0, "{out:?}");
    assert_eq!(out[B::MouthFrownL], 0.0);
    let out = map(&wide_drop).weights;
    assert_eq!(out[B::MouthSmileL], 0.0, "{out:?}");
    assert!(out[B::MouthFrownL] > 0.3, "{out:?}");
    // A stretch (corner out, a little down) is a smile only for the seed as written.
    let stretch = face::corner_image_right(&neutral, 6.0, -1.0);
    assert_eq!(map(&stretch).weights[B::MouthSmileL], 0.0);
    let out =
        strict.map_features(&yanimoji::mapper::features::measure(&face::project(&stretch, 0.0, 0.0, 0.0)));
    assert!(out.weights[B::MouthSmileL] > 0.3, "{:?}", out.weights);
}

#[test]
fn the_bindings_hold_exactly() {
    let neutral = face::neutral();
    let brows = face::moved(&neutral, &[17, 18, 19, 20, 21], Vec3::new(0.0, -6.0, 0.0));
    let brows = face::moved(&brows, &[22, 23, 24, 25, 26], Vec3::new(0.0, -3.0, 0.0));
    let narrow = face::moved(&brows, &[48, 49, 59, 60], Vec3::new(5.0, 0.0, 0.0));
    let narrow = face::moved(&narrow, &[54, 53, 55, 64], Vec3::new(-5.0, 0.0, 0.0));
    // §3.7: a funnel narrows and opens the mouth.
    let open = face::moved(&narrow, &[65, 66, 67], Vec3::new(0.0, 8.0, 0.0));
    let wide_eyes = face::moved(&open, &[37, 38, 43, 44], Vec3::new(0.0, -2.0, 0.0));
    let w = map(&wide_eyes).weights;
    assert!(w[B::EyeUpL] > 0.0 && w[B::EyeUpR] > 0.0, "{w:?}");
    assert_eq!(w[B::EyeOpenL], w[B::EyeUpL]);
    assert_eq!(w[B::EyeOpenR], w[B::EyeUpR]);
    // BrowsU_C and LipsPucker are bound as §3.9 says only strict (ours have rules of their own).
    let seed = Seed::new(&Profile::default(), &face::calibration(), &Smoothing::None).unwrap().strict();
    let w = seed.map_features(&seed.measure(&face::project(&wide_eyes, 0.0, 0.0, 0.0))).weights;
    assert!(w[B::BrowsUL] > 0.0 && w[B::BrowsUR] > w[B::BrowsUL], "{w:?}");
    assert!(w[B::LipsFunnel] > 0.0 && w[B::EyeUpL] > 0.0 && w[B::EyeUpR] > 0.0, "{w:?}");
    assert_eq!(w[B::BrowsUC], 0.8 * (w[B::BrowsUL] + w[B::BrowsUR]) / 2.0);
    assert_eq!(w[B::LipsPucker], w[B::LipsFunnel] / 2.0);
    assert_eq!(w[B::EyeOpenL], w[B::EyeUpL]);
    assert_eq!(w[B::EyeOpenR], w[B::EyeUpR]);
}

#[test]
fn closing_the_image_left_eye_blinks_the_subjects_right_eye() {
    // Upper lid 37–38 of the image-left eye (subject's right) down onto the lower lid.
    let closed = face::moved(&face::neutral(), &[37, 38], Vec3::new(0.0, 9.5, 0.0));
    let w = map(&closed).weights;
    assert!(w[B::EyeBlinkR] > 0.9, "{w:?}");
    assert_eq!(w[B::EyeBlinkL], 0.0);
    let squint = face::moved(&face::neutral(), &[46, 47], Vec3::new(0.0, -3.0, 0.0));
    let w = map(&squint).weights;
    assert!(w[B::EyeSquintL] > 0.3 && w[B::EyeSquintR] == 0.0 && w[B::EyeBlinkL] == 0.0, "{w:?}");
}

#[test]
fn raising_one_brow_raises_that_side_and_lowering_it_lowers() {
    let up = face::moved(&face::neutral(), &[22, 23, 24, 25, 26], Vec3::new(0.0, -6.0, 0.0));
    let w = map(&up).weights;
    assert!(w[B::BrowsUL] > 0.3 && w[B::BrowsUR] == 0.0, "{w:?}");
    let down = face::moved(&face::neutral(), &[17, 18, 19, 20, 21], Vec3::new(0.0, 4.0, 0.0));
    let w = map(&down).weights;
    assert!(w[B::BrowsDR] > 0.3 && w[B::BrowsDL] == 0.0 && w[B::BrowsUR] == 0.0, "{w:?}");
}

#[test]
fn sideways_chin_is_jaw_and_sideways_lips_are_mouth() {
    let neutral = face::neutral();
    // The chin and lower face to image-right: the subject's left.
    let mut jaw =
        face::moved(&neutral, &[6, 7, 8, 9, 10, 55, 56, 57, 58, 59, 65, 66, 67], Vec3::new(6.0, 0.0, 0.0));
    jaw = face::moved(&jaw, &[48, 54, 60, 64], Vec3::new(3.0, 0.0, 0.0));
    let w = map(&jaw).weights;
    assert!(w[B::JawLeft] > 0.3 && w[B::JawRight] == 0.0, "{w:?}");
    assert_eq!(w[B::JawOpen], 0.0, "66 sliding across under 62 is not an opening");
    assert_eq!(w[B::MouthLeft], 0.0, "the mouth only followed the jaw");
    let lips: Vec<usize> = (48..68).collect();
    let w = map(&face::moved(&neutral, &lips, Vec3::new(-6.0, 0.0, 0.0))).weights;
    assert!(w[B::MouthRight] > 0.3 && w[B::MouthLeft] == 0.0 && w[B::JawRight] == 0.0, "{w:?}");
}

#[test]
fn head_rotation_signs_follow_the_readme() {
    let neutral = face::neutral();
    let pose = |yaw, pitch, roll| map_landmarks(&face::project(&neutral, yaw, pitch, roll)).pose;
    // Nose tip to image-right is positive yaw.
    let right = pose(20.0, 0.0, 0.0);
    assert!(face::project(&neutral, 20.0, 0.0, 0.0).point(30).x > face::frontal().point(30).x);
    assert!(right.yaw > 10.0 && right.yaw < 30.0, "{right:?}");
    assert!(pose(-20.0, 0.0, 0.0).yaw < -10.0);
    // Face tipping down is positive pitch.
    assert!(pose(0.0, 15.0, 0.0).pitch > 5.0, "{:?}", pose(0.0, 15.0, 0.0));
    assert!(pose(0.0, -15.0, 0.0).pitch < -5.0);
    // Roll is the chin line's angle: exact for a pure in-plane rotation.
    let rolled = pose(0.0, 0.0, 10.0);
    assert!((rolled.roll - 10.0).abs() < 0.01, "{rolled:?}");
    // Scaled into [0, 1] over 60°: never beyond ±30°.
    assert!(pose(80.0, 0.0, 0.0).yaw <= 30.0);
}

#[test]
fn a_pure_roll_changes_no_expression() {
    let w = map_landmarks(&face::project(&face::neutral(), 0.0, 0.0, 25.0)).weights;
    for (shape, v) in w.iter() {
        assert!(v < 1e-3, "{shape} = {v} from an in-plane rotation");
    }
}

#[test]
fn weights_do_not_depend_on_the_face_size_in_pixels() {
    let lm = face::project(
        &face::jaw_open(&face::corner_image_left(&face::neutral(), 4.0, 2.0), 12.0),
        0.0,
        0.0,
        0.0,
    );
    let big = lm.map(|_, p| (p - face::ORIGIN) * 2.5 + face::ORIGIN).unwrap();
    let (a, b) = (map_landmarks(&lm).weights, map_landmarks(&big).weights);
    for ((shape, x), (_, y)) in a.iter().zip(b.iter()) {
        assert!((x - y).abs() < 1e-4, "{shape}: {x} vs {y}");
    }
}

#[test]
fn held_outputs_stay_zero_and_the_bias_moves_only_rule_outputs() {
    let mut profile = Profile::default();
    profile.bias = 0.1;
    let seed = Seed::new(&profile, &face::calibration(), &Smoothing::None).unwrap();
    let w = seed.map_features(&yanimoji::mapper::features::measure(&face::frontal())).weights;
    for (shape, v) in w.iter() {
        match (role(shape), shape) {
            // §3.6 after eq. 33: the smile reads C > 0, so the frown is excluded, exactly.
            (Role::Rule, B::MouthFrownL | B::MouthFrownR) => assert_eq!(v, 0.0, "{shape}"),
            (Role::Rule | Role::Extension, _) => assert!((v - 0.1).abs() < 1e-6, "{shape} = {v}"),
            (Role::Held, _) => assert_eq!(v, 0.0, "{shape}"),
            (Role::Bound, _) => {}
        }
    }
    assert_eq!(w[B::EyeOpenL], w[B::EyeUpL]);
    // The seed as written (`--seed-strict`): our extensions are held at 0 (C or not), BrowsU_C and
    // LipsPucker bound as §3.9 says.
    let strict = seed.strict();
    let w = strict.map_features(&yanimoji::mapper::features::measure(&face::frontal())).weights;
    for (shape, v) in w.iter() {
        match (role(shape), shape) {
            (Role::Extension, B::BrowsUC | B::LipsPucker) | (Role::Bound, _) => {}
            (Role::Extension | Role::Held, _) => assert_eq!(v, 0.0, "strict {shape}"),
            (Role::Rule, B::MouthFrownL | B::MouthFrownR) => assert_eq!(v, 0.0, "{shape}"),
            (Role::Rule, _) => assert!((v - 0.1).abs() < 1e-6, "strict {shape} = {v}"),
        }
    }
    assert_eq!(w[B::BrowsUC], 0.8 * (w[B::BrowsUL] + w[B::BrowsUR]) / 2.0);
    assert_eq!(w[B::LipsPucker], w[B::LipsFunnel] / 2.0);
}

#[test]
fn the_smile_frown_exclusion_holds_whatever_the_bias() {
    // A dropped image-right corner frowns the subject's left; with a widened corner the smile is
    // detected and the frown is 0 exactly, with the bias C added before (eq. 33) or not.
    let drop = face::corner_image_right(&face::neutral(), 0.0, -5.0);
    let wide_drop = face::corner_image_right(&face::neutral(), 6.0, -5.0);
    for bias in [-0.05, 0.0, 0.1] {
        let mut profile = Profile::default();
        profile.bias = bias;
        // The seed's rules as written: our smile gate (the corner must rise) leaves no smile on a
        // dropped corner to exclude a frown by.
        let seed = Seed::new(&profile, &face::calibration(), &Smoothing::None).unwrap().strict();
        let at = |p: &[Vec3; 68]| {
            seed.map_features(&yanimoji::mapper::features::measure(&face::project(p, 0.0, 0.0, 0.0))).weights
        };
        let (frown, both) = (at(&drop), at(&wide_drop));
        assert!(both[B::MouthSmileL] > 0.0, "C = {bias}: {both:?}");
        assert_eq!(both[B::MouthFrownL], 0.0, "C = {bias}: an excluded frown reads {}", both[B::MouthFrownL]);
        if frown[B::MouthSmileL] == 0.0 {
            assert!(frown[B::MouthFrownL] > 0.3, "C = {bias}: {frown:?}");
        } else {
            assert_eq!(
                frown[B::MouthFrownL],
                0.0,
                "C = {bias}: smile {} beside a frown",
                frown[B::MouthSmileL]
            );
        }
    }
}
