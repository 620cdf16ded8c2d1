//! Seed §4 fitting on the bundled avatar: the fit lowers the slack (also on samples it never saw),
//! keeps every output monotone, learns a C under which the zero-control set stays below γ (all but 1 % of its outputs), is
//! deterministic, the shipped profile is the current fit, and `yanimoji fit` refuses bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use yanimoji::blendshape::Blendshape;
use yanimoji::face::{FaceParams, Generator, Identity};
use yanimoji::mapper::features::measure;
use yanimoji::mapper::fit::{self, FitSample, Fitted, CONTROL_SHARE, GAMMA};
use yanimoji::mapper::profile::{Role, ALL_RULES, FITTED_JSON};
use yanimoji::mapper::seed::{combine, finish, ramped};
use yanimoji::mapper::{Calibration, Profile, Seed, Smoothing};
use yanimoji::report::fit_set::{fit_frames, fit_on, fit_profile, fit_samples, FitSpec};
use yanimoji::Weights;

fn avatar_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("avatars/yanimoji-head.glb")
}

fn generator() -> &'static Generator {
    static GENERATOR: OnceLock<Generator> = OnceLock::new();
    GENERATOR
        .get_or_init(|| Generator::from_avatar(&yanimoji::avatar::load(&avatar_path()).unwrap()).unwrap())
}

/// The shipped settings' samples and fit, computed once for the whole file.
fn shipped() -> &'static (Vec<FitSample>, Fitted) {
    static SHIPPED: OnceLock<(Vec<FitSample>, Fitted)> = OnceLock::new();
    SHIPPED.get_or_init(|| {
        let spec = FitSpec::default();
        let (fitted, samples) = fit_on(&fit_frames(generator(), &spec).unwrap(), &spec).unwrap();
        (samples, fitted)
    })
}

#[test]
fn the_shipped_profile_is_the_current_fit() {
    let (_, fitted) = shipped();
    assert_eq!(
        fitted.profile.to_json_string(),
        FITTED_JSON,
        "src/mapper/default_profile.json is stale: cargo run --release -- fit --out src/mapper/default_profile.json"
    );
    assert_eq!(Profile::fitted(), fitted.profile);
}

#[test]
fn the_fit_lowers_the_slack_on_its_samples_and_on_unseen_ones() {
    let (samples, fitted) = shipped();
    let default = fit::slack(&Profile::default(), samples).unwrap();
    let after = fit::slack(&fitted.profile, samples).unwrap();
    assert!((fitted.slack_start - default).abs() < 1e-12);
    assert!(after < 0.9 * default, "fitted {after} vs default {default}");
    // Other identities and expressions (another seed): the gain is not memorised.
    let frames = fit_frames(generator(), &FitSpec { samples: 900, seed: 77, ..FitSpec::default() }).unwrap();
    let unseen =
        fit_samples(&frames, &fitted.profile, yanimoji::mapper::SeedVariant::PoseCompensated).unwrap();
    let (default, after) =
        (fit::slack(&Profile::default(), &unseen).unwrap(), fit::slack(&fitted.profile, &unseen).unwrap());
    assert!(after < 0.9 * default, "unseen: fitted {after} vs default {default}");
}

#[test]
fn fitted_outputs_are_monotone_in_their_measure_and_in_their_shape() {
    let profile = &shipped().1.profile;
    for shape in ALL_RULES {
        let p = profile.params(shape).unwrap();
        assert!(
            p.ignore >= 0.0
                && p.max > p.ignore
                && (fit::AMPLIFIER_MIN..=fit::AMPLIFIER_MAX).contains(&p.amplifier),
            "{shape}: {p:?}"
        );
        let ramp = p.ramp().unwrap();
        assert_eq!(ramp.apply(0.0), 0.0, "{shape} is not 0 at neutral");
        let values: Vec<f32> = (0..=400).map(|k| ramp.apply(k as f32 * 0.005 * p.max)).collect();
        assert!(values.windows(2).all(|w| w[1] >= w[0]), "{shape}");
        assert_eq!(*values.last().unwrap(), 1.0, "{shape} never reaches 1");
    }
    // End to end on 8 random identities: sweeping each seed-defined shape alone never lowers its
    // output (1e-4 for float noise), and the full shape registers. The fit's coverage box (ignore ≤
    // ½, max ≤ 2× the median full measure, amplifier ≥ 1) guarantees ≥ ⅓ at the median of the fit
    // set's identities; these are other identities, so 0.25 for the median and 0.1 for each.
    use Blendshape as B;
    let shapes = [
        B::JawOpen,
        B::MouthSmileL,
        B::MouthSmileR,
        B::LipsFunnel,
        B::BrowsUL,
        B::BrowsUR,
        B::EyeBlinkL,
        B::EyeBlinkR,
    ];
    let mut full = vec![Vec::new(); shapes.len()];
    for k in 0..8 {
        let identity = Identity::random(5, k);
        let face = |weights: Weights| {
            generator()
                .generate(&FaceParams { weights, identity, ..FaceParams::default() })
                .unwrap()
                .landmarks
        };
        let neutral = face(Weights::NEUTRAL);
        let lead_in: Vec<_> = (0..30).map(|i| (i as f64 / 30.0, neutral)).collect();
        let calibration =
            Calibration::from_lead_in(lead_in.iter().map(|(t, l)| (*t, l))).unwrap().calibration;
        let seed = Seed::new(profile, &calibration, &Smoothing::None).unwrap();
        for (n, &shape) in shapes.iter().enumerate() {
            let outputs: Vec<f32> = (0..=20)
                .map(|k| {
                    seed.map_features(&measure(&face(Weights::NEUTRAL.with(shape, k as f32 / 20.0)))).weights
                        [shape]
                })
                .collect();
            assert!(outputs.windows(2).all(|w| w[1] >= w[0] - 1e-4), "{shape}: {outputs:?}");
            assert!(outputs[20] > 0.1, "{shape} at full strength reads {} on identity {k}", outputs[20]);
            full[n].push(outputs[20]);
        }
    }
    for (n, shape) in shapes.iter().enumerate() {
        full[n].sort_by(f32::total_cmp);
        assert!(full[n][4] > 0.25, "{shape} at full strength: {:?}", full[n]);
    }
}

#[test]
fn the_bias_keeps_all_but_the_allowed_share_of_zero_control_outputs_below_gamma() {
    let (samples, fitted) = shipped();
    let profile = &fitted.profile;
    assert!((-0.1..=0.1).contains(&profile.bias), "C = {}", profile.bias);
    let mut ramps = [yanimoji::mapper::rel::RelParams::linear(0.0, 1.0).ramp().unwrap(); Blendshape::COUNT];
    for (shape, p) in profile.rules() {
        ramps[shape.index()] = p.ramp().unwrap();
    }
    let controls: Vec<&FitSample> = samples.iter().filter(|s| s.control).collect();
    assert_eq!(controls.len(), samples.len() / 3);
    let mut worst = 0.0_f32;
    let (mut outputs, mut above) = (0_usize, 0_usize);
    for s in controls {
        assert!(s.truth.iter().all(|(_, w)| w < GAMMA), "a control sample's truth is not below γ");
        let w = combine(&ramps, profile.bias, &s.inputs, false);
        assert_eq!(w, finish(ramped(&ramps, &s.inputs), profile.bias, false));
        for b in Blendshape::ALL {
            if yanimoji::mapper::profile::role(b) == Role::Held {
                assert_eq!(w[b], 0.0);
            }
            if yanimoji::mapper::profile::role(b) != Role::Held {
                outputs += 1;
                above += usize::from(w[b] >= GAMMA);
            }
            worst = worst.max(w[b]);
        }
    }
    // Eq. 31 with the fit's allowed share (the worst 1 %: extreme poses) above γ.
    let share = above as f32 / outputs as f32;
    assert!(share <= CONTROL_SHARE, "{above} of {outputs} zero-control outputs reach γ");
    assert!(worst < 1.0 && worst == fitted.control_max, "{worst} vs {}", fitted.control_max);
}

#[test]
fn the_same_seed_gives_the_same_profile_and_another_seed_another() {
    let spec = FitSpec { samples: 300, seed: 9, ..FitSpec::default() };
    let a = fit_profile(generator(), &spec).unwrap().profile.to_json_string();
    let b = fit_profile(generator(), &spec).unwrap().profile.to_json_string();
    assert_eq!(a, b);
    let c = fit_profile(generator(), &FitSpec { seed: 10, ..spec }).unwrap().profile.to_json_string();
    assert_ne!(a, c);
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).output().expect("the binary runs")
}

#[test]
fn bad_input_to_fit_exits_2_and_writes_nothing() {
    let dir = tempfile::Builder::new()
        .prefix(&format!("yanimoji-fit-cli-{}-", std::process::id()))
        .tempdir()
        .unwrap();
    let out = dir.path().join("p.json");
    let out_s = out.to_str().unwrap();
    let avatar = avatar_path();
    let avatar_s = avatar.to_str().unwrap();
    let missing = dir.path().join("missing.glb");
    let unwritable = dir.path().join("no-such-dir/p.json");
    let cases: [(Vec<&str>, &str); 5] = [
        (vec!["fit", "--samples", "0", "--avatar", avatar_s, "--out", out_s], "--samples"),
        (vec!["fit", "--frontal-share", "1.5", "--avatar", avatar_s, "--out", out_s], "--frontal-share"),
        (vec!["fit", "--frontal-share", "NaN", "--avatar", avatar_s, "--out", out_s], "--frontal-share"),
        (vec!["fit", "--avatar", missing.to_str().unwrap(), "--out", out_s], "missing.glb"),
        (
            vec!["fit", "--samples", "30", "--avatar", avatar_s, "--out", unwritable.to_str().unwrap()],
            "no-such-dir",
        ),
    ];
    for (args, names) in cases {
        let result = run(&args);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(names), "{args:?}: {stderr}");
        assert!(!out.exists() && !unwritable.exists(), "{args:?} left a file");
    }
    // And a good run writes a profile that loads.
    let result = run(&["fit", "--samples", "60", "--avatar", avatar_s, "--out", out_s]);
    assert_eq!(result.status.code(), Some(0), "{}", String::from_utf8_lossy(&result.stderr));
    Profile::load(&out).unwrap();
    let result = run(&["fit", "--unfitted", "--out", out_s]);
    assert_eq!(result.status.code(), Some(0));
    assert_eq!(Profile::load(&out).unwrap(), Profile::default());
}

#[test]
fn the_frontal_share_of_the_fit_set_is_frontal_in_whole_triples() {
    let frontal = |share: f64| {
        let spec = FitSpec { samples: 600, seed: 31, frontal_share: share, ..FitSpec::default() };
        let frames: Vec<_> =
            fit_frames(generator(), &spec).unwrap().groups.into_iter().flat_map(|(_, f)| f).collect();
        assert_eq!(frames.len(), 600);
        let is_frontal: Vec<bool> = frames.iter().map(|f| f.pose == yanimoji::HeadPose::default()).collect();
        // A sweep, its random expression and its control share their pose kind.
        assert!(is_frontal.chunks(3).all(|t| t.iter().all(|&f| f == t[0])), "share {share}");
        is_frontal.iter().filter(|&&f| f).count() as f64 / 600.0
    };
    assert_eq!(frontal(0.0), 0.0);
    assert_eq!(frontal(1.0), 1.0);
    let half = frontal(0.5);
    assert!((0.4..0.6).contains(&half), "{half}");
}
