//! Calibration on the first second (seed §2.3): window, fps from timestamps, motion warnings, JSON
//! round trip, and errors for short or disordered lead-ins and bad files.

mod mapper_common;

use mapper_common as face;
use yanimoji::mapper::features::{measure, Feature};
use yanimoji::mapper::{Calibration, CalibrationError, CalibrationWarning, Mapper, Profile, Seed, Smoothing};

#[test]
fn the_window_is_the_first_second_and_fps_comes_from_the_timestamps() {
    // 25 fps for 2 s: the first second is frames 0..25, and the later (open-jaw) frames are not read.
    let open = face::project(&face::jaw_open(&face::neutral(), 20.0), 0.0, 0.0, 0.0);
    let frames: Vec<_> =
        (0..50).map(|i| (i as f64 / 25.0, if i < 25 { face::frontal() } else { open })).collect();
    let calibrated = Calibration::from_lead_in(frames.iter().map(|(t, l)| (*t, l))).unwrap();
    let c = calibrated.calibration;
    assert_eq!(c.frames, 25);
    assert!((c.fps - 25.0).abs() < 1e-9, "{}", c.fps);
    assert!(calibrated.warnings.is_empty());
    assert_eq!(c.lead_in_motion_iod, 0.0);
    assert_eq!(c.neutral, measure(&face::frontal()));
    assert!((c.interocular_px - face::frontal().interocular_distance()).abs() < 1e-3);
}

#[test]
fn exactly_one_second_is_enough_and_less_is_an_error() {
    let enough = face::lead_in(30);
    assert!(Calibration::from_lead_in(enough.iter().map(|(t, l)| (*t, l))).is_ok());
    let short = face::lead_in(29);
    let e = Calibration::from_lead_in(short.iter().map(|(t, l)| (*t, l))).unwrap_err();
    assert!(matches!(e, CalibrationError::TooShort { frames: 29, .. }), "{e}");
    assert!(e.to_string().contains("shorter than the 1 s calibration window"), "{e}");
    let none: Vec<(f64, yanimoji::Landmarks)> = Vec::new();
    assert!(Calibration::from_lead_in(none.iter().map(|(t, l)| (*t, l))).is_err());
    let mut disordered = face::lead_in(40);
    disordered[7].0 = disordered[6].0;
    let e = Calibration::from_lead_in(disordered.iter().map(|(t, l)| (*t, l))).unwrap_err();
    assert!(matches!(e, CalibrationError::NonIncreasing { index: 7, .. }), "{e}");
}

#[test]
fn a_lead_in_with_every_point_in_one_place_is_refused() {
    let collapsed = yanimoji::Landmarks::new([glam::Vec2::ZERO; 68]).unwrap();
    let frames: Vec<_> = (0..30).map(|i| (f64::from(i) / 30.0, collapsed)).collect();
    let e = Calibration::from_lead_in(frames.iter().map(|(t, l)| (*t, l))).unwrap_err();
    assert!(matches!(e, CalibrationError::Degenerate { .. }), "{e}");
    assert!(e.to_string().contains("not a face"), "{e}");
}

#[test]
fn a_moving_lead_in_is_warned_about_as_data_and_jitter_is_not() {
    // ±1 px of deterministic jitter on every coordinate: far below the threshold.
    let jittered: Vec<_> = (0..30)
        .map(|i| {
            let lm = face::frontal().map(|k, p| {
                p + glam::Vec2::new(((i * 7 + k) % 3) as f32 - 1.0, ((i + k * 5) % 3) as f32 - 1.0)
            });
            (i as f64 / 30.0, lm.unwrap())
        })
        .collect();
    let calm = Calibration::from_lead_in(jittered.iter().map(|(t, l)| (*t, l))).unwrap();
    assert!(calm.warnings.is_empty(), "{:?}", calm.warnings);
    assert!(calm.calibration.lead_in_motion_iod > 0.0 && calm.calibration.lead_in_motion_iod < 0.02);
    // A head turning 15° during the lead-in.
    let turning: Vec<_> = (0..30)
        .map(|i| (i as f64 / 30.0, face::project(&face::neutral(), i as f32 * 0.5, 0.0, 0.0)))
        .collect();
    let moving = Calibration::from_lead_in(turning.iter().map(|(t, l)| (*t, l))).unwrap();
    match moving.warnings.as_slice() {
        [CalibrationWarning::Moving { std_iod, .. }] => assert!(*std_iod > 0.05, "{std_iod}"),
        other => panic!("expected one motion warning, got {other:?}"),
    }
}

#[test]
fn calibration_files_round_trip_and_bad_ones_are_named() {
    let dir = tempfile::Builder::new()
        .prefix(&format!("yanimoji-mapper-calibration-{}-", std::process::id()))
        .tempdir()
        .unwrap();
    let c = face::calibration();
    let path = dir.path().join("c.json");
    std::fs::write(&path, c.to_json_string()).unwrap();
    assert_eq!(Calibration::load(&path).unwrap(), c);
    let text = c.to_json_string();
    assert!(text.contains("\"mouth_canthus_ratio\""), "{text}");
    let missing = text.replace("\"chin_drop\"", "\"chin_dropped\"");
    std::fs::write(&path, missing).unwrap();
    let e = Calibration::load(&path).unwrap_err().to_string();
    assert!(e.contains("c.json") && e.contains("chin_dropped"), "{e}");
    std::fs::write(&path, "{}").unwrap();
    assert!(Calibration::load(&path).unwrap_err().to_string().contains("c.json"));
    // A file saved before our extension measures: they are measured on its neutral points.
    let mut old: serde_json::Value = serde_json::from_str(&text).unwrap();
    let neutral = old["neutral"].as_object_mut().unwrap();
    for k in yanimoji::mapper::features::EXTENSION_FEATURES {
        assert!(neutral.remove(k.name()).is_some(), "{}", k.name());
    }
    std::fs::write(&path, old.to_string()).unwrap();
    let loaded = Calibration::load(&path).unwrap();
    for k in yanimoji::mapper::features::Feature::ALL {
        assert!(
            (loaded.neutral[k] - c.neutral[k]).abs() < 1e-5,
            "{}: {} vs {}",
            k.name(),
            loaded.neutral[k],
            c.neutral[k]
        );
    }
    old["points"] = serde_json::Value::Null;
    std::fs::write(&path, old.to_string()).unwrap();
    let e = Calibration::load(&path).unwrap_err().to_string();
    assert!(e.contains("c.json") && e.contains("missing"), "{e}");
}

#[test]
fn smoothing_inside_the_mapper_lags_a_step_then_settles_on_the_unsmoothed_value() {
    let calibration = face::calibration();
    let open = face::project(&face::jaw_open(&face::neutral(), 20.0), 0.0, 0.0, 0.0);
    let mut plain = Seed::new(&Profile::default(), &calibration, &Smoothing::None).unwrap();
    let mut averaged = Seed::new(&Profile::default(), &calibration, &Smoothing::uniform(3)).unwrap();
    let target = plain.map(0.0, &open).weights[yanimoji::Blendshape::JawOpen];
    let mut history = Vec::new();
    for i in 0..10 {
        averaged.map(i as f64 / 30.0, &face::frontal());
    }
    for i in 10..14 {
        history.push(averaged.map(i as f64 / 30.0, &open).weights[yanimoji::Blendshape::JawOpen]);
    }
    assert!(history[0] < history[1] && history[1] < target, "{history:?} → {target}");
    assert!(
        (history[2] - target).abs() < 1e-5 && (history[3] - target).abs() < 1e-5,
        "{history:?} → {target}"
    );
    // The measures are averaged (eq. 20 smooths the ratio), not the weights: after one open frame the
    // mouth measure is a third of the way, then the JawOpen ramp (ignore 0.01, max 0.25) applies.
    // Averaging the weight instead would give target / 3, which the dead zone makes differ by 0.028.
    let (n, o) =
        (calibration.neutral[Feature::MouthAbsolutePercent], measure(&open)[Feature::MouthAbsolutePercent]);
    let expected = ((o - n) / 3.0 - 0.01) / 0.24;
    assert!((history[0] - expected).abs() < 1e-5, "{} vs {expected}", history[0]);
    assert!((history[0] - target / 3.0).abs() > 0.02);
}

#[test]
fn a_lead_in_that_does_not_face_the_camera_is_warned_about() {
    let still = |yaw: f32, pitch: f32| {
        let frames: Vec<_> =
            (0..30).map(|i| (i as f64 / 30.0, face::project(&face::neutral(), yaw, pitch, 0.0))).collect();
        Calibration::from_lead_in(frames.iter().map(|(t, l)| (*t, l))).unwrap().warnings
    };
    assert!(still(0.0, 0.0).is_empty(), "{:?}", still(0.0, 0.0));
    assert!(still(6.0, -6.0).is_empty(), "{:?}", still(6.0, -6.0));
    for (yaw, pitch) in [(15.0, 0.0), (-15.0, 0.0), (0.0, 15.0), (0.0, -15.0)] {
        match still(yaw, pitch).as_slice() {
            [CalibrationWarning::NotFrontal { yaw_deg, pitch_deg }] => {
                let read = if yaw != 0.0 { *yaw_deg } else { *pitch_deg };
                assert!(
                    read.signum() == f32::signum(yaw + pitch) && read.abs() > 10.0,
                    "{yaw}, {pitch}: {read}"
                );
                assert!(still(yaw, pitch)[0].to_string().contains("does not face the camera"));
            }
            other => panic!("yaw {yaw}, pitch {pitch}: expected one frontal warning, got {other:?}"),
        }
    }
}
