//! `yanimoji map`: landmarks (synth JSONL, a landmark file, or a `.pts` folder) → weights and head
//! pose as JSON Lines, through the seed mapper.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use serde::Serialize;

use yanimoji::blendshape::Weights;
use yanimoji::face::Generator;
use yanimoji::mapper::input::{self, InputKind};
use yanimoji::mapper::solve::{Solve, SolveSettings};
use yanimoji::mapper::{Calibration, Mapper, OneEuroParams, Profile, Seed, Smoothing};
use yanimoji::output::atomic;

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

/// Flags of `yanimoji map`.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// Input: synth JSON Lines, a face_recognition JSON / .pts file (one frame), or a folder of .pts files.
    #[arg(long = "in")]
    pub input: PathBuf,
    /// Output JSON Lines: {"frame","t","weights":{name:w},"pose":{"yaw","pitch","roll"}} per frame.
    #[arg(long)]
    pub out: PathBuf,
    /// The mapper.
    #[arg(long, value_enum, default_value_t = MapperChoice::Seed)]
    pub mapper: MapperChoice,
    /// A profile JSON (θ and C); the shipped fitted profile (`Profile::fitted`) otherwise.
    #[arg(long)]
    pub profile: Option<PathBuf>,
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
    /// Use this calibration (from --save-calibration) instead of the input's first second.
    /// Required for a single frame, which has no neutral lead-in.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Write the calibration made from the lead-in to this file.
    #[arg(long)]
    pub save_calibration: Option<PathBuf>,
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
        args.fps > 0.0 && args.fps.is_finite(),
        "--fps must be a positive number, got {}",
        args.fps
    );
    let profile = match &args.profile {
        Some(path) => Profile::load(path)?,
        None => Profile::fitted(),
    };
    let sequence = input::read(&args.input, args.fps)?.accept(args.calibration.is_none())?;
    let single_solve = args.mapper == MapperChoice::Solve && sequence.kind == InputKind::SingleFrame;
    let calibration = match &args.calibration {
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
    let mut mapper: Box<dyn Mapper> = match args.mapper {
        MapperChoice::Seed => {
            let calibration = calibration.as_ref().context("the seed mapper is calibrated above")?;
            Box::new(Seed::new(&profile, calibration, &smoothing)?)
        }
        MapperChoice::Solve => {
            let avatar = yanimoji::avatar::load(&args.avatar)?;
            let generator = Generator::from_avatar(&avatar)?;
            let mut solve =
                Solve::new(generator.model().clone(), generator.camera(), SolveSettings::default());
            if sequence.kind != InputKind::SingleFrame {
                let t0 = sequence.frames.first().map_or(0.0, |f| f.t_s);
                let lead_in: Vec<_> =
                    sequence.frames.iter().take_while(|f| f.t_s < t0 + 1.0).map(|f| f.landmarks).collect();
                let fit = solve.calibrate(&lead_in);
                eprintln!(
                    "solve calibration: {} frames, residual {:.2} px rms, identity {:?}",
                    lead_in.len(),
                    fit.rms_residual_px,
                    fit.identity.to_array()
                );
            }
            Box::new(solve)
        }
    };
    atomic::write_with(&args.out, |w| {
        for frame in &sequence.frames {
            let out = mapper.map(frame.t_s, &frame.landmarks);
            let pose = Pose { yaw: out.pose.yaw, pitch: out.pose.pitch, roll: out.pose.roll };
            let line = OutputLine { frame: frame.frame, t: frame.t_s, weights: &out.weights, pose };
            serde_json::to_writer(&mut *w, &line)?;
            w.write_all(b"\n")?;
        }
        Ok(())
    })?;
    if let (Some(path), Some(calibration)) = (&args.save_calibration, &calibration) {
        atomic::write(path, calibration.to_json_string().as_bytes())?;
    }
    for bad in &sequence.bad {
        eprintln!("warning: skipped {bad}");
    }
    let calibrated_on = calibration.as_ref().map_or_else(
        || "none: the avatar as built".to_string(),
        |c| format!("{} frames at {:.2} fps", c.frames, c.fps),
    );
    eprintln!(
        "mapped {} frame(s) from {} to {} (calibration: {calibrated_on}); skipped {} bad frame(s)",
        sequence.frames.len(),
        args.input.display(),
        args.out.display(),
        sequence.bad.len()
    );
    Ok(Outcome::Ok)
}
