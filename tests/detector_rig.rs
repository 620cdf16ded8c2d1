//! The rig through the real detector: round trips on detected points of rendered samples, and the
//! detector's observability table. Needs dlib's 68-point model (`.ci/run` installs it).

mod bundled_support;

use std::sync::OnceLock;

use yanimoji::avatar::observability::ObservabilityClass;
use yanimoji::blendshape::Blendshape;
use yanimoji::detect::{self, LandmarkDetector};
use yanimoji::face::Contour;
use yanimoji::mapper::solve::{DetectorProfile, SolveSettings};
use yanimoji::report::detected::{
    detected_classes, detected_observability, neutral_sweep, DetectorRig, GROUPS,
};
use yanimoji::report::detections::SavedDetections;
use yanimoji::report::{self, LandmarkSource, MapperConfig, RoundTripSpec};

fn detector() -> &'static LandmarkDetector {
    static DETECTOR: OnceLock<LandmarkDetector> = OnceLock::new();
    DETECTOR.get_or_init(|| {
        let model = detect::locate_model(None).unwrap_or_else(|e| panic!("{e}"));
        LandmarkDetector::new(detect::load_predictor(&model).unwrap_or_else(|e| panic!("{e}")), 1)
            .with_box_jitter(detect::BoxJitter::STABLE)
    })
}

#[test]
fn a_round_trip_through_the_detector_maps_detected_points_and_reports_them() {
    let (avatar, generator) = (bundled_support::avatar(), bundled_support::generator());
    let rig = DetectorRig::new(avatar, generator, detector());
    let spec = RoundTripSpec {
        count: 6,
        samples_per_identity: 3,
        max_yaw_deg: 20.0,
        max_pitch_deg: 10.0,
        seed: 11,
        ..RoundTripSpec::default()
    };
    let classes = [ObservabilityClass::Strong; Blendshape::COUNT];
    let mapper = MapperConfig::Solve(SolveSettings::default());
    let result =
        report::run_from(generator, &classes, &spec, &mapper, LandmarkSource::Detector(&rig)).unwrap();
    let d = result.detector.as_ref().expect("a detector report");
    assert_eq!(d.lead_in_misses, 0);
    assert_eq!(result.count + d.sample_misses, 6);
    assert_eq!(d.disagreement.frames, result.count + 2, "every sample and each identity's lead-in");
    assert_eq!(d.disagreement.groups, ["jaw", "brows", "nose", "eyes", "mouth"]);
    assert!((0.005..0.3).contains(&d.disagreement.all_iod), "{d:?}");
    // The mapper saw detected points, not the generator's.
    for sample in &result.samples {
        let generated = generator.generate(&sample.params).unwrap().landmarks;
        let moved =
            (0..68).map(|i| (sample.landmarks.point(i) - generated.point(i)).length()).fold(0.0, f32::max);
        assert!(moved > 1.0, "detected points equal the generated ones");
    }
    let text = report::table::text(&result);
    assert!(text.contains("detected vs generated points over 8 frames"), "{text}");
    assert!(
        text.contains("held at 0 by the mapper (no motion it can see): EyeIn_L, EyeIn_R, EyeOut_L, EyeOut_R")
    );

    // Saved and replayed, the same pictures give the same report without rendering, for either
    // mapper; another spec's run refuses them.
    let saved = result.detections.as_ref().expect("a detector run records its detections");
    let saved = SavedDetections::from_json_lines(&saved.to_json_lines()).unwrap();
    let replayed =
        report::run_from(generator, &classes, &spec, &mapper, LandmarkSource::Saved(&saved, None)).unwrap();
    assert_eq!(serde_json::to_string(&replayed).unwrap(), serde_json::to_string(&result).unwrap());
    let other = RoundTripSpec { seed: 12, ..spec };
    let refused = report::run_from(generator, &classes, &other, &mapper, LandmarkSource::Saved(&saved, None));
    assert!(refused.is_err_and(|e| e.to_string().contains("--seed")));
    // With the shipped profile of how dlib sees the bundled avatar, the solver builds and maps.
    let profile = std::sync::Arc::new(DetectorProfile::shipped());
    let profiled = report::run_from(
        generator,
        &classes,
        &spec,
        &MapperConfig::Solve(SolveSettings::detected()),
        LandmarkSource::Saved(&saved, Some(&profile)),
    )
    .unwrap();
    assert_eq!(profiled.count, result.count);
}

#[test]
fn the_detector_observability_table_classes_each_shape_by_detected_motion() {
    let (avatar, generator) = (bundled_support::avatar(), bundled_support::generator());
    let rig = DetectorRig::new(avatar, generator, detector());
    let rows = detected_observability(&rig).expect("the neutral face is found");
    assert_eq!(rows.len(), Blendshape::COUNT);
    let class = |b: Blendshape| rows.iter().find(|r| r.blendshape == b).unwrap().class;
    assert_eq!(class(Blendshape::JawOpen), ObservabilityClass::Strong);
    assert!(rows.iter().all(|r| r.max_iod.is_some_and(|v| v.is_finite() && v >= 0.0)));
    let classes = detected_classes(&rows);
    assert_eq!(classes[Blendshape::JawOpen.index()], ObservabilityClass::Strong);
    // The detector sees less than the anchors move: no shape is stronger than JawOpen's anchors.
    let jaw = rows.iter().find(|r| r.blendshape == Blendshape::JawOpen).unwrap().max_iod.unwrap();
    assert!(rows.iter().all(|r| r.max_iod.unwrap() <= jaw));
}

#[test]
fn the_neutral_pose_sweep_measures_where_the_detector_puts_each_point() {
    let (avatar, generator) = (bundled_support::avatar(), bundled_support::generator());
    let rig = DetectorRig::new(avatar, generator, detector());
    let anchored = neutral_sweep(&rig, Contour::Anchored).expect("faces found");
    let silhouette = neutral_sweep(&rig, Contour::Silhouette).expect("faces found");
    let outline = neutral_sweep(&rig, Contour::Outline).expect("faces found");
    for sweep in [&anchored, &silhouette, &outline] {
        assert_eq!((sweep.poses, sweep.missed), (15, 0), "every pose of the sweep is found");
        assert_eq!(sweep.point_iod.len(), 68);
        assert!(sweep.point_iod.iter().all(|v| (0.001..0.5).contains(v)), "{sweep:?}");
        // The summaries are the per-point means, grouped.
        let mean =
            |r: std::ops::Range<usize>| sweep.point_iod[r.clone()].iter().sum::<f32>() / r.len() as f32;
        assert!((sweep.jaw_iod - mean(0..17)).abs() < 1e-6 && (sweep.inner_iod - mean(17..68)).abs() < 1e-6);
        for ((_, range), &iod) in GROUPS.iter().zip(&sweep.groups.mean_iod) {
            assert!((iod - mean(range.clone())).abs() < 1e-4, "{iod} against {}", mean(range.clone()));
        }
    }
    // The contour moves only the jaw line; the silhouette is nearer where the detector puts it,
    // and spread evenly along it (as the annotation protocol spaces the jaw) nearer still.
    for sweep in [&silhouette, &outline] {
        assert_eq!(anchored.point_iod[17..], sweep.point_iod[17..]);
    }
    assert!(silhouette.jaw_iod < anchored.jaw_iod, "{} against {}", silhouette.jaw_iod, anchored.jaw_iod);
    assert!(outline.jaw_iod < silhouette.jaw_iod, "{} against {}", outline.jaw_iod, silhouette.jaw_iod);
}

#[test]
fn saved_detections_carry_the_detectors_classes_whatever_groups_the_table() {
    let dir = tempfile::Builder::new()
        .prefix(&format!("yanimoji-saved-classes-{}-", std::process::id()))
        .tempdir()
        .unwrap();
    let saved = dir.path().join("saved.jsonl");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_yanimoji"))
        .args(["roundtrip", "--landmarks", "detector", "--classes", "anchors", "--count", "1", "--seed", "3"])
        .arg("--save-detections")
        .arg(&saved)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("classes from the avatar's observability table"), "{table}");
    let text = std::fs::read_to_string(&saved).unwrap();
    let header: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    let classes: Vec<char> = header["classes"].as_str().unwrap().chars().collect();
    // The anchors class the gaze shapes U (they move no anchor); dlib sees the irises move.
    let gaze = Blendshape::EyeInL.index();
    assert_ne!(classes[gaze], 'U', "the header holds the anchors' classes: {}", header["classes"]);
    assert_eq!(classes[Blendshape::JawOpen.index()], 'S');
}
