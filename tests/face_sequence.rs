//! Sequences: the calibration lead-in, event curves, bounded smooth head motion, fixed flags and
//! determinism.

use yanimoji::face::random::respects_exclusions;
use yanimoji::face::sequence::{smoothstep, HeadBounds, SequenceError, SequenceSpec};
use yanimoji::face::Sequence;
use yanimoji::{Blendshape, HeadPose, Weights};

fn spec(frames: usize, fps: f32, seed: u64) -> SequenceSpec {
    SequenceSpec { frames, fps, seed, ..SequenceSpec::default() }
}

#[test]
fn the_first_second_is_neutral_and_frontal_then_things_happen() {
    for fps in [24.0f32, 30.0, 59.94] {
        let seq = Sequence::new(spec(600, fps, 3)).unwrap();
        let lead = seq.lead_in_frames();
        assert!(lead as f32 >= fps, "at least one second: {lead} frames at {fps}");
        for f in seq.frames().take(lead) {
            assert!(f.t_s < 1.0 + 1e-9);
            assert_eq!(f.weights, Weights::NEUTRAL, "frame {}", f.index);
            assert_eq!(f.pose, HeadPose::FRONTAL, "frame {}", f.index);
        }
        let later: Vec<_> = seq.frames().skip(lead).collect();
        assert!(later.iter().any(|f| f.weights != Weights::NEUTRAL));
        assert!(later.iter().any(|f| f.pose.yaw.abs() > 1.0));
    }
}

#[test]
fn curves_are_smooth_bounded_and_keep_the_exclusions() {
    let fps = 60.0;
    let seq = Sequence::new(spec(60 * 30, fps, 8)).unwrap();
    let frames: Vec<_> = seq.frames().collect();
    let bounds = HeadBounds::default();
    for f in &frames {
        assert!(f.weights.iter().all(|(_, w)| (0.0..=1.0).contains(&w)));
        assert!(respects_exclusions(&f.weights), "frame {}: {:?}", f.index, f.weights);
        assert!(f.pose.yaw.abs() <= bounds.yaw_deg + 1e-4);
        assert!(f.pose.pitch.abs() <= bounds.pitch_deg + 1e-4);
        assert!(f.pose.roll.abs() <= bounds.roll_deg + 1e-4);
        assert!(f.pose.translation.x.abs() <= bounds.translation_m + 1e-6);
    }
    // Smooth: the fastest onset is 0.15 s, and smoothstep's slope peaks at 1.5/duration, so a
    // weight changes by at most 1.5 / (0.15 s · 60 fps) ≈ 0.167 per frame.
    for pair in frames.windows(2) {
        for b in Blendshape::ALL {
            let dw = (pair[1].weights[b] - pair[0].weights[b]).abs();
            assert!(dw <= 1.5 / (0.15 * fps) + 1e-3, "{b} jumps {dw} at frame {}", pair[1].index);
        }
        // Head: Σ 2π f A ≤ 2π · 0.4 Hz · 25° ≈ 63°/s plus the fade-in, ≈ 1.2° per frame at 60 fps.
        assert!((pair[1].pose.yaw - pair[0].pose.yaw).abs() < 1.6, "frame {}", pair[1].index);
    }
    // Events reach full weight (the hold) and go back to neutral between events.
    let peak =
        frames.iter().map(|f| f.weights.iter().map(|(_, w)| w).fold(0.0, f32::max)).fold(0.0, f32::max);
    assert!(peak > 0.5);
    assert!(frames.iter().skip(seq.lead_in_frames() + 1).any(|f| f.weights == Weights::NEUTRAL));
}

#[test]
fn smoothstep_is_the_cubic_with_flat_ends() {
    assert_eq!(smoothstep(-1.0), 0.0);
    assert_eq!(smoothstep(0.5), 0.5);
    assert_eq!(smoothstep(2.0), 1.0);
    assert!((smoothstep(0.25) - (3.0 * 0.0625 - 2.0 * 0.015625)).abs() < 1e-12);
    assert!(smoothstep(1e-4) < 1e-7, "zero slope at the start");
}

#[test]
fn everything_is_a_function_of_the_seed() {
    let a: Vec<_> = Sequence::new(spec(300, 30.0, 1)).unwrap().frames().collect();
    let b: Vec<_> = Sequence::new(spec(300, 30.0, 1)).unwrap().frames().collect();
    let c: Vec<_> = Sequence::new(spec(300, 30.0, 2)).unwrap().frames().collect();
    assert_eq!(a, b);
    assert_ne!(a, c);
    // Random access: frame 200 alone equals frame 200 of the run.
    assert_eq!(Sequence::new(spec(300, 30.0, 1)).unwrap().frame(200), a[200]);
}

#[test]
fn fixed_flags_hold_on_every_frame_and_one_frame_has_no_lead_in() {
    let smile = Weights::NEUTRAL.with(Blendshape::MouthSmileL, 0.6);
    let fixed = SequenceSpec { weights: Some(smile), yaw: Some(20.0), roll: Some(-5.0), ..spec(90, 30.0, 4) };
    let seq = Sequence::new(fixed).unwrap();
    for f in seq.frames() {
        assert_eq!((f.weights, f.pose.yaw, f.pose.roll), (smile, 20.0, -5.0), "frame {}", f.index);
    }
    assert!(seq.frames().any(|f| f.pose.pitch != 0.0), "unfixed pitch still moves");
    let one =
        Sequence::new(SequenceSpec { weights: Some(smile), yaw: Some(20.0), ..spec(1, 30.0, 4) }).unwrap();
    assert_eq!(one.lead_in_frames(), 0);
    let f = one.frame(0);
    assert_eq!((f.weights, f.pose), (smile, HeadPose::from_degrees(20.0, 0.0, 0.0)));
}

#[test]
fn bad_specs_are_errors() {
    assert_eq!(Sequence::new(spec(0, 30.0, 0)).unwrap_err(), SequenceError::NoFrames);
    for fps in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        assert!(
            matches!(Sequence::new(spec(10, fps, 0)), Err(SequenceError::Bad { name: "fps", .. })),
            "{fps}"
        );
    }
    let short = SequenceSpec { lead_in_s: 0.5, ..spec(10, 30.0, 0) };
    assert!(Sequence::new(short).is_err());
    let nan_yaw = SequenceSpec { yaw: Some(f32::NAN), ..spec(10, 30.0, 0) };
    assert!(Sequence::new(nan_yaw).is_err());
    let heavy =
        SequenceSpec { weights: Some(Weights::NEUTRAL.with(Blendshape::JawOpen, 1.5)), ..spec(10, 30.0, 0) };
    assert!(Sequence::new(heavy).is_err());
}
