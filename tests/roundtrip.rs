//! The round trip through the library: the solver meets the targets on the bundled avatar
//! (noise-free and with 1 px noise, random identities, |yaw|, |pitch| ≤ 30°), and the report has
//! the fields and classes it promises.

use yanimoji::avatar::{self, observability};
use yanimoji::blendshape::Blendshape;
use yanimoji::face::{Generator, Noise};
use yanimoji::mapper::solve::SolveSettings;
use yanimoji::report::{self, MapperConfig, RoundTrip, RoundTripSpec};

fn run(count: usize, noise_px: f32) -> RoundTrip {
    let avatar =
        avatar::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("avatars/yanimoji-head.glb"))
            .unwrap();
    let generator = Generator::from_avatar(&avatar).unwrap();
    let mut classes = [observability::ObservabilityClass::Unobservable; Blendshape::COUNT];
    for row in observability::observability(&avatar).unwrap().rows {
        classes[row.blendshape.unwrap().index()] = row.class;
    }
    let spec = RoundTripSpec { count, seed: 11, noise: Noise::Pixels(noise_px), ..RoundTripSpec::default() };
    report::run(&generator, &classes, &spec, &MapperConfig::Solve(SolveSettings::default())).unwrap()
}

#[test]
fn solve_meets_the_noise_free_targets() {
    let r = run(300, 0.0);
    assert_eq!(r.count, 300);
    assert!(r.summary.mae_strong_moderate <= 0.02, "{:?}", r.summary);
    assert!(r.summary.pose_mae_deg <= 0.5, "{:?}", r.summary);
    let jaw = r.blendshapes.iter().find(|b| b.name == "JawOpen").unwrap();
    assert_eq!(jaw.observability, 'S');
    assert!(jaw.pearson.unwrap() > 0.99 && jaw.activation_accuracy.unwrap() > 0.99, "{jaw:?}");
    let json = serde_json::to_value(&r).unwrap();
    for key in ["mapper", "count", "blendshapes", "summary"] {
        assert!(json.get(key).is_some(), "{key}");
    }
    for key in ["name", "observability", "mae", "max_error", "pearson", "activation_accuracy"] {
        assert!(json["blendshapes"][0].get(key).is_some(), "{key}");
    }
    for key in ["mae_strong_moderate", "mae_all", "pose_mae_deg"] {
        assert!(json["summary"].get(key).is_some(), "{key}");
    }
}

#[test]
fn solve_meets_the_one_pixel_noise_targets() {
    let r = run(300, 1.0);
    assert!(r.summary.mae_strong_moderate <= 0.06, "{:?}", r.summary);
    assert!(r.summary.pose_mae_deg <= 2.0, "{:?}", r.summary);
}

#[test]
fn the_seed_summary_is_sparsity_honest_and_consistent_with_its_rows() {
    let avatar =
        avatar::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("avatars/yanimoji-head.glb"))
            .unwrap();
    let generator = Generator::from_avatar(&avatar).unwrap();
    let mut classes = [observability::ObservabilityClass::Unobservable; Blendshape::COUNT];
    for row in observability::observability(&avatar).unwrap().rows {
        classes[row.blendshape.unwrap().index()] = row.class;
    }
    let spec = RoundTripSpec { count: 200, seed: 11, ..RoundTripSpec::default() };
    let seed = MapperConfig::Seed {
        profile: Box::new(yanimoji::mapper::Profile::fitted()),
        variant: yanimoji::mapper::SeedVariant::PoseCompensated,
    };
    let r = report::run(&generator, &classes, &spec, &seed).unwrap();
    let s = &r.summary;
    let rows: Vec<_> = r.blendshapes.iter().filter(|b| matches!(b.observability, 'S' | 'M')).collect();
    let mean_zero = rows.iter().map(|b| b.mae_zero).sum::<f32>() / rows.len() as f32;
    assert!((s.mae_zero - mean_zero).abs() < 1e-5, "{s:?}");
    assert!(s.mae_zero > 0.0 && (s.skill - (1.0 - s.mae_strong_moderate / s.mae_zero)).abs() < 1e-5, "{s:?}");
    for v in [s.false_positive_rate, s.activation] {
        assert!((0.0..=1.0).contains(&v), "{s:?}");
    }
    // Held shapes read 0: their rows score as the zero predictor, never fire and never detect.
    let held = r.blendshapes.iter().find(|b| b.name == "MouthDimple_L").unwrap();
    assert_eq!((held.mae, held.false_positive_rate), (held.mae_zero, Some(0.0)));
    let csv = report::table::csv(&r);
    assert!(csv.lines().next().unwrap().ends_with("mae_zero,mae_active,false_positive_rate,skill"), "{csv}");
    assert!(csv.lines().last().unwrap().starts_with("S+M,"), "{csv}");
    let json = serde_json::to_value(&r).unwrap();
    for key in ["mae_zero", "skill", "mae_active", "false_positive_rate", "activation", "mae_strong_moderate"]
    {
        assert!(json["summary"].get(key).is_some(), "{key}");
    }
    let text = report::table::text(&r);
    assert!(text.contains("skill") && text.contains("false_positive_rate"), "{text}");
}

#[test]
fn unobservable_shapes_are_reported_as_such() {
    let r = run(40, 0.0);
    let eye_in = r.blendshapes.iter().find(|b| b.name == "EyeIn_L").unwrap();
    assert_eq!(eye_in.observability, 'U');
}
