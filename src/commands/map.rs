//! `yanimoji map`: landmarks (synth or detect JSONL, an OpenFace CSV, a landmark file, or a `.pts`
//! folder) → weights and head pose as JSON Lines, a Live Link Face CSV or ARKit JSON, through the
//! seed mapper or the solver.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use yanimoji::mapper::input::{self, Sequence};
use yanimoji::mapper::{MapperKind, OneEuroParams, Profile};
use yanimoji::output::curves::CurveFrame;
use yanimoji::output::distinct;

use super::map_build::BuiltMapper;
use super::{map_output, Outcome};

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
    /// The mapper (solve calibrates the face shape on the first second and ignores --smooth).
    #[arg(long, value_enum, default_value_t = MapperKind::Seed)]
    pub mapper: MapperKind,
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

/// Runs `yanimoji map`: check the flags, read the landmarks, build and calibrate the mapper, map
/// every frame, write the outputs, report.
pub fn run(args: MapArgs) -> anyhow::Result<Outcome> {
    check_flags(&args)?;
    let profile = match &args.profile {
        Some(path) => Profile::load(path)?,
        None => Profile::fitted(),
    };
    let sequence = input::read(&args.input, args.fps)?.accept(args.calibration.is_none())?;
    let mut mapper = BuiltMapper::new(&args, &profile, &sequence)?;
    let mapped = map_frames(mapper.as_mapper(), &sequence);
    map_output::write(&args, &mapped, mapper.calibration_json())?;
    report(&args, &sequence, &mapper.calibrated_on(args.calibration.as_deref()));
    Ok(Outcome::Ok)
}

/// Flag combinations that cannot work, and outputs that would overwrite inputs or each other.
fn check_flags(args: &MapArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.detector_profile.is_none() || args.mapper == MapperKind::Solve,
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
    Ok(distinct::check(&inputs, &outputs)?)
}

fn map_frames(mapper: &mut dyn yanimoji::mapper::Mapper, sequence: &Sequence) -> Vec<CurveFrame> {
    sequence
        .frames
        .iter()
        .map(|frame| {
            let out = mapper.map(frame.t_s, &frame.landmarks);
            CurveFrame { frame: frame.frame, t_s: frame.t_s, weights: out.weights, pose: out.pose }
        })
        .collect()
}

/// The skipped frames' warnings and the one-line summary, on stderr.
fn report(args: &MapArgs, sequence: &Sequence, calibrated_on: &str) {
    for bad in &sequence.bad {
        eprintln!("warning: skipped {bad}");
    }
    for lost in &sequence.skipped {
        eprintln!("warning: skipped {lost}");
    }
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
}
