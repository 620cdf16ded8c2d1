//! `yanimoji map`: landmarks (synth or detect JSONL, an OpenFace CSV, a landmark file, or a `.pts`
//! folder) → weights and head pose as JSON Lines, a Live Link Face CSV or ARKit JSON, through the
//! seed mapper or the solver.

use yanimoji::mapper::input::{self, LeadIn, Sequence};
use yanimoji::mapper::{MapperKind, Profile};
use yanimoji::output::curves::CurveFrame;
use yanimoji::output::distinct;

pub use super::map_args::MapArgs;
use super::map_build::BuiltMapper;
use super::{map_output, Outcome};

/// Runs `yanimoji map`: check the flags, read the landmarks, build and calibrate the mapper, map
/// every frame, write the outputs, report.
pub fn run(args: MapArgs) -> anyhow::Result<Outcome> {
    check_flags(&args)?;
    let profile = match &args.profile {
        Some(path) => Profile::load(path)?,
        None => Profile::fitted(),
    };
    let lead_in = if args.calibration.is_none() { LeadIn::Calibrates } else { LeadIn::Ordinary };
    let sequence = input::read(&args.input, args.fps)?.accept(lead_in)?;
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
    Ok(distinct::check_text(&inputs, &[], &outputs)?)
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
