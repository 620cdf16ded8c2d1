//! `yanimoji roundtrip`: generate samples with known truth, map them, and report the error per
//! blendshape as a table (stdout), JSON, CSV and a PNG chart.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, ensure, Context};
use clap::{Args, ValueEnum};

use yanimoji::avatar::{self, observability};
use yanimoji::detect::{self, LandmarkDetector};
use yanimoji::face::{Generator, Noise};
use yanimoji::mapper::solve::{DetectorProfile, SolveSettings};
use yanimoji::mapper::{MapperKind, Profile, SeedVariant};
use yanimoji::output::{atomic, distinct};
use yanimoji::report::detected::{detected_classes, detected_observability, DetectorRig};
use yanimoji::report::{self, LandmarkSource, MapperConfig, RoundTripSpec};

use super::synth::{ContourChoice, IdentityChoice};
use super::Outcome;

/// Most samples of one run: each keeps about 1.2 kB (parameters, landmarks, recovered weights
/// and pose) for the report, so this bounds it near 120 MB.
pub const MAX_COUNT: usize = 100_000;

/// Flags of `roundtrip`.
#[derive(Debug, Args)]
pub struct RoundtripArgs {
    /// Which mapper to measure.
    #[arg(long, value_enum, default_value_t = MapperKind::Solve)]
    pub mapper: MapperKind,
    /// A seed-mapper profile JSON (θ and C); the shipped fitted profile otherwise.
    #[arg(long)]
    pub profile: Option<PathBuf>,
    /// Seed mapper: the algorithm exactly as written, without our pose compensation.
    #[arg(long)]
    pub seed_strict: bool,
    /// Number of samples.
    #[arg(long, default_value_t = 1000)]
    pub count: usize,
    /// Seed of everything random.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Gaussian landmark noise σ in pixels.
    #[arg(long, default_value_t = 0.0)]
    pub noise_px: f32,
    /// Yaw drawn uniformly within ±this, degrees.
    #[arg(long, default_value_t = 30.0)]
    pub max_yaw: f32,
    /// Pitch drawn uniformly within ±this, degrees.
    #[arg(long, default_value_t = 30.0)]
    pub max_pitch: f32,
    /// Roll drawn uniformly within ±this, degrees.
    #[arg(long, default_value_t = 10.0)]
    pub max_roll: f32,
    /// Random identities (a new one every 20 samples, each with its own calibration) or the
    /// avatar as built.
    #[arg(long, value_enum, default_value_t = IdentityChoice::Random)]
    pub identity: IdentityChoice,
    /// Jaw points on their anchors or on the visible outline.
    #[arg(long, value_enum, default_value_t = ContourChoice::Anchored)]
    pub contour: ContourChoice,
    /// Write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the table as CSV here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Draw the errors by blendshape to this PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Solve: ridge on every weight, px² (default from `SolveSettings`).
    #[arg(long)]
    pub ridge_px2: Option<f64>,
    /// Solve: lasso on every weight, px² (default from `SolveSettings`).
    #[arg(long)]
    pub lasso_px2: Option<f64>,
    /// The avatar.
    #[arg(long, default_value = yanimoji::avatar::BUNDLED_PATH)]
    pub avatar: PathBuf,
    /// Where the mapper's landmarks come from: the generator's points, or each frame rendered
    /// (the generator's camera and identity) and run through dlib's detector and predictor.
    #[arg(long, value_enum, default_value_t = LandmarkChoice::Anchors)]
    pub landmarks: LandmarkChoice,
    /// Group the table by the anchors' observability classes or the detector's (`avatar info
    /// --detector`) [default: the detector's with `--landmarks detector`].
    #[arg(long, value_enum)]
    pub classes: Option<LandmarkChoice>,
    /// With `--landmarks detector`: dlib's 68-point model [default: $YANIMOJI_DLIB_MODEL, else
    /// /usr/share/dlib/shape_predictor_68_face_landmarks.dat].
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// With `--landmarks detector`: average the predictor over (2K+1)³ boxes around each face's
    /// box (shifted and scaled by up to K steps of 1/90 of its side); 0 gives dlib's own points.
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub box_jitter: u32,
    /// With `--landmarks detector`: also write every picture's detected points here, to replay
    /// with `--detections` or fit on with `fit-detector`.
    #[arg(long)]
    pub save_detections: Option<PathBuf>,
    /// Replay the detections saved by an earlier run with the same `--count`, `--seed`, pose
    /// bounds and `--identity` instead of rendering (implies `--landmarks detector`).
    #[arg(long, conflicts_with = "save_detections")]
    pub detections: Option<PathBuf>,
    /// Solve through the detector: how the detector sees the avatar (`fit-detector`), or `none`
    /// for the anchors as they are [default: the shipped profile, for the bundled avatar].
    #[arg(long)]
    pub detector_profile: Option<String>,
    /// Instead of generated samples, map this `synth` sequence (JSON Lines with `landmarks`,
    /// `truth`, `pose`, `identity`, `camera`) as `map` would, calibrated on its first second.
    #[arg(long, requires = "animation")]
    pub sequence: Option<PathBuf>,
    /// With `--sequence`: write an animation (.png/.apng or .gif) of the truth render, the
    /// landmarks over it, and the render of what the mapper recovered, frame by frame.
    #[arg(long, requires = "sequence")]
    pub animation: Option<PathBuf>,
    /// With `--sequence`: each panel's edge, pixels.
    #[arg(long, default_value_t = 192)]
    pub size: u32,
    /// With `--sequence`: samples per pixel of each panel.
    #[arg(long, default_value_t = 4)]
    pub spp: u32,
}

/// `--landmarks`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LandmarkChoice {
    /// The generator's points: the avatar's anchors, posed and projected.
    Anchors,
    /// Rendered pictures through the face detector and shape predictor.
    Detector,
}

/// Runs `roundtrip` on generated samples (`--sequence` runs in `roundtrip_animation`).
pub fn run(args: RoundtripArgs) -> anyhow::Result<Outcome> {
    if !(1..=MAX_COUNT).contains(&args.count) {
        bail!(
            "--count {}: must be 1 to {MAX_COUNT} (each sample's record is kept for the report)",
            args.count
        );
    }
    let landmarks = if args.detections.is_some() { LandmarkChoice::Detector } else { args.landmarks };
    if args.save_detections.is_some() && landmarks != LandmarkChoice::Detector {
        bail!("--save-detections needs --landmarks detector");
    }
    if landmarks == LandmarkChoice::Detector && args.noise_px != 0.0 {
        bail!("--noise-px with --landmarks detector: the detector's points carry their own error");
    }
    for (flag, v) in [
        ("--noise-px", args.noise_px),
        ("--max-yaw", args.max_yaw),
        ("--max-pitch", args.max_pitch),
        ("--max-roll", args.max_roll),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("{flag} must be a finite number ≥ 0, got {v}");
        }
    }
    if args.max_yaw >= 80.0 || args.max_pitch >= 80.0 {
        bail!("--max-yaw and --max-pitch must stay below 80° (the face turns away from the camera)");
    }
    for (flag, v) in [("--ridge-px2", args.ridge_px2), ("--lasso-px2", args.lasso_px2)] {
        if let Some(v) = v.filter(|v| !(v.is_finite() && *v >= 0.0)) {
            bail!("{flag} must be a finite number ≥ 0, got {v}");
        }
    }
    let box_jitter = super::box_jitter(args.box_jitter)?;
    let mut inputs = vec![("--avatar", args.avatar.as_path())];
    inputs.extend(args.profile.as_deref().map(|p| ("--profile", p)));
    inputs.extend(args.model.as_deref().map(|p| ("--model", p)));
    inputs.extend(args.detections.as_deref().map(|p| ("--detections", p)));
    if let Some(p) = args.detector_profile.as_deref().filter(|p| *p != "none") {
        inputs.push(("--detector-profile", std::path::Path::new(p)));
    }
    let text: Vec<(&str, &std::path::Path)> =
        [("--json", &args.json), ("--csv", &args.csv), ("--save-detections", &args.save_detections)]
            .into_iter()
            .filter_map(|(flag, path)| path.as_deref().map(|p| (flag, p)))
            .collect();
    let plot: Vec<(&str, &std::path::Path)> =
        args.plot.as_deref().map(|p| ("--plot", p)).into_iter().collect();
    distinct::check_text(&inputs, &plot, &text)?;
    let table_to_stderr = text.iter().any(|(_, p)| atomic::is_stdout(p));
    let mapper = match args.mapper {
        MapperKind::Seed => MapperConfig::Seed {
            profile: Box::new(match &args.profile {
                Some(path) => Profile::load(path)?,
                None => Profile::fitted(),
            }),
            variant: SeedVariant::strict_if(args.seed_strict),
        },
        MapperKind::Solve => {
            let defaults = if landmarks == LandmarkChoice::Detector {
                SolveSettings::detected()
            } else {
                SolveSettings::default()
            };
            MapperConfig::Solve(SolveSettings {
                ridge_px2: args.ridge_px2.unwrap_or(defaults.ridge_px2),
                lasso_px2: args.lasso_px2.unwrap_or(defaults.lasso_px2),
                ..defaults
            })
        }
    };
    let avatar = avatar::load(&args.avatar)?;
    let generator = Generator::from_avatar(&avatar)?;
    let table = observability::observability(&avatar).with_context(|| {
        format!("{}: no landmark anchors, so no observability table", args.avatar.display())
    })?;
    let mut classes = table.classes();
    let saved = match &args.detections {
        Some(path) => {
            let saved = super::read_saved_detections(path)?;
            ensure!(
                saved.box_jitter == box_jitter,
                "{}: saved with --box-jitter {}; this run asks for {} (give the same)",
                path.display(),
                saved.box_jitter.steps(),
                args.box_jitter
            );
            Some(saved)
        }
        None => None,
    };
    let by_detector = args.classes.unwrap_or(landmarks) == LandmarkChoice::Detector;
    let detector = if saved.is_none() && (landmarks == LandmarkChoice::Detector || by_detector) {
        let model = detect::locate_model(args.model.as_deref())?;
        Some(LandmarkDetector::new(detect::load_predictor(&model)?, 1).with_box_jitter(box_jitter))
    } else {
        None
    };
    let rig = detector.as_ref().map(|d| DetectorRig::new(&avatar, &generator, d));
    // The detector's classes: for the table when it is grouped by them, and for the header of
    // saved detections whatever groups the table (a replay may group by them).
    let detector_classes = match (&saved, &rig) {
        (Some(saved), _) => Some(saved.classes),
        (None, Some(rig)) if by_detector || args.save_detections.is_some() => {
            let rows = detected_observability(rig)
                .with_context(|| format!("{}: no face found on the neutral render", args.avatar.display()))?;
            Some(detected_classes(&rows))
        }
        _ => None,
    };
    if let (true, Some(detected)) = (by_detector, detector_classes) {
        classes = detected;
    }
    let profile = match (args.mapper, landmarks) {
        (MapperKind::Solve, LandmarkChoice::Detector) => detector_profile(args.detector_profile.as_deref())?,
        _ => None,
    };
    let rig = rig.map(|r| r.with_profile(profile.clone()));
    let spec = RoundTripSpec {
        count: args.count,
        seed: args.seed,
        noise: Noise::Pixels(args.noise_px),
        max_yaw_deg: args.max_yaw,
        max_pitch_deg: args.max_pitch,
        max_roll_deg: args.max_roll,
        random_identity: args.identity == IdentityChoice::Random,
        contour: args.contour.into(),
        ..RoundTripSpec::default()
    };
    let source = match (&saved, &rig, landmarks) {
        (Some(saved), _, _) => LandmarkSource::Saved(saved, profile.as_ref()),
        (None, Some(rig), LandmarkChoice::Detector) => LandmarkSource::Detector(rig),
        _ => LandmarkSource::Anchors,
    };
    let mut result =
        report::run_from(&generator, &classes, &spec, &mapper, source).map_err(|e| {
            match &args.detections {
                Some(path) => anyhow::anyhow!("{}: {e}", path.display()),
                None => e.into(),
            }
        })?;
    result.classes = if by_detector { "detector" } else { "anchors" }.to_owned();
    if let (Some(saving), Some(detected)) = (&mut result.detections, detector_classes) {
        saving.classes = detected;
    }
    // The table goes to standard error when a text output takes standard output.
    if table_to_stderr {
        eprint!("{}", report::table::text(&result));
    } else {
        print!("{}", report::table::text(&result));
    }
    // Every output is made first, then all are written or none.
    let mut files: Vec<(&std::path::Path, Vec<u8>)> = Vec::new();
    if let Some(path) = &args.json {
        let mut json = serde_json::to_vec_pretty(&result)?;
        json.push(b'\n');
        files.push((path, json));
    }
    if let Some(path) = &args.csv {
        files.push((path, report::table::csv(&result).into_bytes()));
    }
    if let (Some(path), Some(detections)) = (&args.save_detections, &result.detections) {
        files.push((path, detections.to_json_lines().into_bytes()));
    }
    if let Some(path) = &args.plot {
        files.push((path, report::plot::chart(&result).encode_png().context("encoding the plot")?));
    }
    let files: Vec<(&std::path::Path, &[u8])> = files.iter().map(|(p, b)| (*p, b.as_slice())).collect();
    atomic::write_all(&files)?;
    Ok(Outcome::Ok)
}

/// `--detector-profile`: a file, `none`, or (absent) the shipped profile.
fn detector_profile(choice: Option<&str>) -> anyhow::Result<Option<Arc<DetectorProfile>>> {
    Ok(match choice {
        Some("none") => None,
        Some(path) => Some(Arc::new(DetectorProfile::load(std::path::Path::new(path))?)),
        None => Some(Arc::new(DetectorProfile::shipped())),
    })
}
