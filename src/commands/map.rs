//! `yanimoji map`: landmarks (synth or detect JSONL, an OpenFace CSV, a landmark file, or a `.pts`
//! folder) → weights and head pose as JSON Lines, a Live Link Face CSV or ARKit JSON, through the
//! seed mapper or the solver.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{ensure, Context};
use clap::{Args, ValueEnum};
use glam::{Affine3A, Mat3, Vec3};
use serde::Serialize;

use yanimoji::blendshape::Weights;
use yanimoji::camera::Camera;
use yanimoji::face::Generator;
use yanimoji::mapper::input::{self, InputKind, Sequence};
use yanimoji::mapper::solve::{image_camera, DetectorProfile, Solve, SolveSettings};
use yanimoji::mapper::{Calibration, CalibrationWarning, Mapper, OneEuroParams, Profile, Seed, Smoothing};
use yanimoji::output::curves::{arkit_json, livelink, CurveFrame};
use yanimoji::output::{atomic, distinct};

use super::render_input::parse_size;
use super::Outcome;

/// Which mapper to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MapperChoice {
    /// The 2018 YAnimoji rules (docs/seed-mapping.md).
    Seed,
    /// The model-based solver: fits pose and bounded weights to the avatar's landmark basis
    /// (`--avatar`); calibrates the face shape on the first second; ignores `--smooth`.
    Solve,
}

/// Which temporal smoothing to apply to the measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SmoothChoice {
    /// None (always the case for a single frame).
    None,
    /// The seed's weighted moving average (§3.2), see --smooth-weights.
    Average,
    /// A One Euro filter, see --min-cutoff-hz and --beta.
    OneEuro,
}

/// The output's layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OutputFormat {
    /// JSON Lines, one frame a line, seed names: {"frame","t","weights":{name:w},"pose":{"yaw","pitch","roll"}} (degrees).
    Jsonl,
    /// Live Link Face's CSV (Timecode, BlendShapeCount, 52 ARKit curves, head and eye angles in radians).
    LivelinkCsv,
    /// One JSON document: {"frames":[{"frame","t","blendShapes":{arkitName:w},"headRotation":{yaw,pitch,roll}}]} (radians).
    ArkitJson,
}

/// Flags of `yanimoji map`.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// Input: synth JSON Lines, an OpenFace 2.0 FeatureExtraction CSV, a face_recognition JSON /
    /// .pts file (one frame), or a folder of .pts files.
    #[arg(long = "in")]
    pub input: PathBuf,
    /// Output file, in the layout --format says.
    #[arg(long)]
    pub out: PathBuf,
    /// Output layout.
    #[arg(long, value_enum, default_value_t = OutputFormat::Jsonl)]
    pub format: OutputFormat,
    /// livelink-csv: the timecode's frame rate [default: the input's, from its median frame
    /// interval, rounded; 60 for a single frame].
    #[arg(long)]
    pub timecode_fps: Option<u32>,
    /// The mapper.
    #[arg(long, value_enum, default_value_t = MapperChoice::Seed)]
    pub mapper: MapperChoice,
    /// A profile JSON (θ and C); the shipped fitted profile (`Profile::fitted`) otherwise.
    #[arg(long)]
    pub profile: Option<PathBuf>,
    /// Seed mapper: the algorithm exactly as written, without our pose compensation.
    #[arg(long)]
    pub seed_strict: bool,
    /// Temporal smoothing of sequences.
    #[arg(long, value_enum, default_value_t = SmoothChoice::Average)]
    pub smooth: SmoothChoice,
    /// Moving-average weights, newest frame first (normalised to sum to 1).
    #[arg(long, value_delimiter = ',', default_value = "1,1,1")]
    pub smooth_weights: Vec<f32>,
    /// One Euro cutoff at rest, Hz.
    #[arg(long, default_value_t = OneEuroParams::default().min_cutoff_hz)]
    pub min_cutoff_hz: f64,
    /// One Euro speed coefficient.
    #[arg(long, default_value_t = OneEuroParams::default().beta)]
    pub beta: f64,
    /// Use this calibration (from --save-calibration with the same --mapper) instead of the
    /// input's first second. Required for a single frame through the seed mapper.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Solve: points from dlib on renders of this avatar; `shipped` is the profile of dlib on
    /// the bundled avatar (`fit-detector` makes others). Weights landmarks by the detector's
    /// spread and lets the fit take its typical errors as errors, not expressions.
    #[arg(long)]
    pub detector_profile: Option<String>,
    /// Write the calibration made from the lead-in to this file (the solver's: identity, neutral
    /// offsets, camera and avatar fingerprint, versioned JSON).
    #[arg(long)]
    pub save_calibration: Option<PathBuf>,
    /// Solve: the camera's focal length in pixels [default: the input's synth camera, else the
    /// image width].
    #[arg(long)]
    pub focal_px: Option<f32>,
    /// Solve: the image the points are in, WIDTHxHEIGHT [default: the input's `image` (detect) or
    /// `camera` (synth) size, else 640x480].
    #[arg(long)]
    pub image_size: Option<String>,
    /// The avatar whose landmark basis `--mapper solve` fits.
    #[arg(long, default_value = yanimoji::avatar::BUNDLED_PATH)]
    pub avatar: PathBuf,
    /// Frame rate of a .pts folder (timestamps are index / fps).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
}

#[derive(Serialize)]
struct OutputLine<'a> {
    frame: u64,
    t: f64,
    weights: &'a Weights,
    pose: Pose,
}

#[derive(Serialize)]
struct Pose {
    yaw: f32,
    pitch: f32,
    roll: f32,
}

/// Runs `yanimoji map`.
pub fn run(args: MapArgs) -> anyhow::Result<Outcome> {
    anyhow::ensure!(
        args.detector_profile.is_none() || args.mapper == MapperChoice::Solve,
        "--detector-profile is for --mapper solve"
    );
    anyhow::ensure!(
        args.fps > 0.0 && args.fps.is_finite(),
        "--fps must be a positive number, got {}",
        args.fps
    );
    let mut inputs = vec![("--in", args.input.as_path()), ("--avatar", args.avatar.as_path())];
    inputs.extend(args.profile.as_deref().map(|p| ("--profile", p)));
    inputs.extend(args.calibration.as_deref().map(|p| ("--calibration", p)));
    let mut outputs = vec![("--out", args.out.as_path())];
    outputs.extend(args.save_calibration.as_deref().map(|p| ("--save-calibration", p)));
    distinct::check_text(&inputs, &[], &outputs)?;
    let profile = match &args.profile {
        Some(path) => Profile::load(path)?,
        None => Profile::fitted(),
    };
    let sequence = input::read(&args.input, args.fps)?.accept(args.calibration.is_none())?;
    let solving = args.mapper == MapperChoice::Solve;
    let single_solve = solving && sequence.kind == InputKind::SingleFrame;
    let calibration = match &args.calibration {
        Some(_) if solving => None,
        Some(path) => Some(Calibration::load(path)?),
        None if single_solve => None,
        None => {
            if sequence.kind == InputKind::SingleFrame {
                anyhow::bail!(
                    "{}: a single frame has no neutral lead-in to calibrate on; pass --calibration FILE \
                     (write one with --save-calibration from a sequence of the same face)",
                    args.input.display()
                );
            }
            let calibrated = Calibration::from_lead_in(sequence.frames.iter().map(|f| (f.t_s, &f.landmarks)))
                .with_context(|| format!("{}: calibration", args.input.display()))?;
            for warning in &calibrated.warnings {
                eprintln!("warning: {}: {warning}", args.input.display());
            }
            Some(calibrated.calibration)
        }
    };
    let smoothing = match (args.smooth, sequence.frames.len()) {
        (SmoothChoice::None, _) | (_, 1) => Smoothing::None,
        (SmoothChoice::Average, _) => Smoothing::Average { weights: args.smooth_weights.clone() },
        (SmoothChoice::OneEuro, _) => Smoothing::OneEuro(OneEuroParams {
            min_cutoff_hz: args.min_cutoff_hz,
            beta: args.beta,
            ..OneEuroParams::default()
        }),
    };
    let mut solver = None;
    let mut seed = None;
    match args.mapper {
        MapperChoice::Seed => {
            let calibration = calibration.as_ref().context("the seed mapper is calibrated above")?;
            let built = Seed::new(&profile, calibration, &smoothing)?;
            if !args.seed_strict && !built.compensates_pose() {
                eprintln!(
                    "warning: the calibration has no neutral points (written before they were saved), so \
                     the seed runs without pose compensation, as with --seed-strict"
                );
            }
            seed = Some(if args.seed_strict { built.strict() } else { built });
        }
        MapperChoice::Solve => solver = Some(calibrated_solver(&args, &sequence)?),
    }
    let mapper: &mut dyn Mapper = match (&mut solver, &mut seed) {
        (Some(solve), _) => solve,
        (None, Some(seed)) => seed,
        (None, None) => unreachable!("one mapper is built above"),
    };
    let mapped: Vec<CurveFrame> = sequence
        .frames
        .iter()
        .map(|frame| {
            let out = mapper.map(frame.t_s, &frame.landmarks);
            CurveFrame { frame: frame.frame, t_s: frame.t_s, weights: out.weights, pose: out.pose }
        })
        .collect();
    let fps = match args.timecode_fps {
        Some(0) => anyhow::bail!("--timecode-fps 0: the rate must be at least 1 frame a second"),
        Some(fps) => fps,
        None => input_rate(&mapped),
    };
    // Both outputs are staged before either is renamed into place: all or nothing.
    let weights = atomic::stage(&args.out, |w| match args.format {
        OutputFormat::Jsonl => write_jsonl(w, &mapped),
        OutputFormat::LivelinkCsv => livelink::write(w, &mapped, fps),
        OutputFormat::ArkitJson => arkit_json::write(w, &mapped),
    })?;
    if let Some(path) = &args.save_calibration {
        let text = match &solver {
            Some(solve) => solve.calibration_json(),
            None => calibration.as_ref().map(Calibration::to_json_string),
        };
        let text = text.with_context(|| {
            format!(
                "--save-calibration {}: no calibration was made (a single frame has no lead-in)",
                path.display()
            )
        })?;
        let calibration = atomic::stage(path, |w| w.write_all(text.as_bytes()))?;
        weights.commit()?;
        calibration.commit()?;
    } else {
        weights.commit()?;
    }
    for bad in &sequence.bad {
        eprintln!("warning: skipped {bad}");
    }
    for lost in &sequence.skipped {
        eprintln!("warning: skipped {lost}");
    }
    let calibrated_on = match (&solver, &calibration, &args.calibration) {
        (Some(_), _, Some(path)) => format!("from {}", path.display()),
        (Some(solve), _, None) => solve
            .calibration()
            .map_or_else(|| "none: the avatar as built".to_string(), |c| format!("{} frames", c.frames)),
        (None, Some(c), _) => format!("{} frames at {:.2} fps", c.frames, c.fps),
        (None, None, _) => "none".to_string(),
    };
    eprintln!(
        "mapped {} frame(s) from {} to {} (calibration: {calibrated_on}); skipped {} bad frame(s){}",
        sequence.frames.len(),
        args.input.display(),
        args.out.display(),
        sequence.bad.len(),
        match sequence.skipped.len() {
            0 => String::new(),
            n => format!(" and {n} the tracker lost"),
        }
    );
    Ok(Outcome::Ok)
}

/// Today's JSON Lines: one frame a line, seed names, degrees.
fn write_jsonl(w: &mut dyn std::io::Write, frames: &[CurveFrame]) -> std::io::Result<()> {
    for f in frames {
        let pose = Pose { yaw: f.pose.yaw, pitch: f.pose.pitch, roll: f.pose.roll };
        let line = OutputLine { frame: f.frame, t: f.t_s, weights: &f.weights, pose };
        serde_json::to_writer(&mut *w, &line)?;
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// The frames' rate in whole frames a second: one over the median interval, rounded, at least 1;
/// 60 (Live Link Face's usual rate) when there is no interval.
fn input_rate(frames: &[CurveFrame]) -> u32 {
    let mut intervals: Vec<f64> = frames.windows(2).map(|p| p[1].t_s - p[0].t_s).collect();
    intervals.sort_by(f64::total_cmp);
    match intervals.get(intervals.len() / 2) {
        Some(&dt) if dt > 0.0 => (1.0 / dt).round().clamp(1.0, 100_000.0) as u32,
        _ => 60,
    }
}

/// The solver for `--avatar` through the input's camera, calibrated from `--calibration` or on
/// the input's first second (warning when that lead-in does not look neutral).
fn calibrated_solver(args: &MapArgs, sequence: &Sequence) -> anyhow::Result<Solve> {
    let avatar = yanimoji::avatar::load(&args.avatar)?;
    let generator = Generator::from_avatar(&avatar)?;
    let camera = solve_camera(args, sequence)?;
    let mut solve = match args.detector_profile.as_deref() {
        None => Solve::new(generator.model().clone(), &camera, SolveSettings::default()),
        Some(choice) => {
            let profile = match choice {
                "shipped" => DetectorProfile::shipped(),
                path => DetectorProfile::load(Path::new(path))?,
            };
            Solve::with_detector_profile(
                generator.model().clone(),
                &camera,
                SolveSettings::detected(),
                Arc::new(profile),
            )
            .map_err(|e| anyhow::anyhow!("--detector-profile {choice}: {e}"))?
        }
    };
    if let Some(path) = &args.calibration {
        solve.load_calibration(path)?;
    } else if sequence.kind != InputKind::SingleFrame {
        let t0 = sequence.frames.first().map_or(0.0, |f| f.t_s);
        let lead_in: Vec<_> = sequence
            .frames
            .iter()
            .take_while(|f| f.t_s < t0 + yanimoji::mapper::calibration::WINDOW_S)
            .map(|f| f.landmarks)
            .collect();
        let fit = solve.calibrate(&lead_in);
        eprintln!(
            "solve calibration: {} frames, residual {:.2} px rms before the neutral offsets, identity {:?}",
            lead_in.len(),
            fit.rms_residual_px,
            fit.identity.to_array()
        );
        if let Some((shape, weight)) = fit.not_neutral() {
            let warning = CalibrationWarning::NotNeutral { shape, weight: weight as f32 };
            eprintln!("warning: {}: {warning}", args.input.display());
        }
    }
    Ok(solve)
}

/// The camera the points were seen through: `--image-size` and `--focal-px`, checked against what
/// the input's lines say (`detect`'s image size, `synth`'s whole camera), the principal point at
/// the image centre unless a synth camera says otherwise. Without either, 640x480.
fn solve_camera(args: &MapArgs, sequence: &Sequence) -> anyhow::Result<Camera> {
    let size = args.image_size.as_deref().map(|text| parse_size("--image-size", text)).transpose()?;
    if let Some(focal) = args.focal_px {
        ensure!(focal.is_finite() && focal > 0.0, "--focal-px {focal}: must be a positive number of pixels");
    }
    let input = args.input.display();
    let Some(image) = sequence.image else {
        let (width, height) = size.unwrap_or_else(|| {
            eprintln!("note: {input} does not give its image size; assuming 640x480 (give --image-size WxH)");
            (640, 480)
        });
        return Ok(image_camera(width, height, args.focal_px));
    };
    if let Some((width, height)) = size {
        ensure!(
            (width, height) == (image.width_px, image.height_px),
            "{input}: --image-size {width}x{height}, but the input's frames are {}x{}",
            image.width_px,
            image.height_px
        );
    }
    let Some((focal, principal)) = image.intrinsics else {
        return Ok(image_camera(image.width_px, image.height_px, args.focal_px));
    };
    if let Some(flag) = args.focal_px {
        ensure!(
            (flag - focal).abs() <= 1e-4 * focal,
            "{input}: --focal-px {flag}, but the input's camera has a {focal} px focal length"
        );
    }
    let pose = match image.world_from_camera {
        None => Affine3A::IDENTITY,
        Some(rows) => {
            let column = |j: usize| Vec3::new(rows[0][j], rows[1][j], rows[2][j]);
            let rotation = Mat3::from_cols(column(0), column(1), column(2));
            let off = (rotation.transpose() * rotation - Mat3::IDENTITY).to_cols_array();
            ensure!(
                off.iter().all(|v| v.abs() < 1e-3),
                "{input}: the camera's world_from_camera is not a rotation and a translation"
            );
            Affine3A::from_mat3_translation(rotation, column(3))
        }
    };
    Ok(Camera::from_intrinsics(focal, principal.into(), image.width_px, image.height_px, pose))
}
