//! `yanimoji score`: `map` output against the truth of the `synth` file it was mapped from, frame
//! by frame, as the round trip's table and sparsity-honest summary (skill against the all-zero
//! predictor, mae_active, false_positive_rate, activation).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use serde_json::Value;

use yanimoji::avatar::{self, observability};
use yanimoji::blendshape::{Blendshape, Weights};
use yanimoji::face::FaceParams;
use yanimoji::landmarks::Landmarks;
use yanimoji::output::{atomic, distinct};
use yanimoji::pose::HeadPose;
use yanimoji::report::{self, SampleResult};

use super::Outcome;

/// Flags of `score`.
#[derive(Debug, Args)]
pub struct ScoreArgs {
    /// The `synth` JSON Lines whose `truth` and `pose` are the answer.
    #[arg(long)]
    pub truth: PathBuf,
    /// The `map` JSON Lines to score (`weights` and `pose` per frame, matched by `frame`).
    #[arg(long)]
    pub weights: PathBuf,
    /// Leave out the frames of the first second (the calibration lead-in, neutral by definition).
    #[arg(long)]
    pub after_lead_in: bool,
    /// The avatar whose observability classes group the table.
    #[arg(long, default_value = yanimoji::avatar::BUNDLED_PATH)]
    pub avatar: PathBuf,
    /// Also write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// One frame of either file: its time, weights and pose.
struct Frame {
    t_s: f64,
    weights: Weights,
    pose: HeadPose,
}

fn number(value: &Value, what: &str) -> Result<f32, String> {
    let v = value.as_f64().ok_or_else(|| format!("{what} is not a number"))?;
    let narrow = v as f32;
    if narrow.is_finite() {
        Ok(narrow)
    } else {
        Err(format!("{what} = {v} is not a finite 32-bit number"))
    }
}

fn parse_frame(line: &Value, weights_key: &str) -> Result<(u64, Frame), String> {
    let frame = line.get("frame").and_then(Value::as_u64).ok_or("no \"frame\" number")?;
    let t_s = line.get("t").and_then(Value::as_f64).ok_or("no \"t\" time")?;
    let map = line
        .get(weights_key)
        .and_then(Value::as_object)
        .ok_or_else(|| format!("no \"{weights_key}\" object of blendshape weights"))?;
    let mut weights = Weights::NEUTRAL;
    for (name, value) in map {
        let shape = Blendshape::from_name(name).ok_or_else(|| format!("unknown blendshape `{name}`"))?;
        weights[shape] = number(value, name)?;
    }
    let pose = line.get("pose").ok_or("no \"pose\"")?;
    let angle = |axis: &str| number(pose.get(axis).unwrap_or(&Value::Null), &format!("pose.{axis}"));
    let pose = HeadPose::from_degrees(angle("yaw")?, angle("pitch")?, angle("roll")?);
    Ok((frame, Frame { t_s, weights, pose }))
}

fn read(path: &Path, weights_key: &str) -> anyhow::Result<BTreeMap<u64, Frame>> {
    let text = yanimoji::input::bounded::read_text(path, yanimoji::input::bounded::Cap::Text)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let mut frames = BTreeMap::new();
    for (n, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let at = || format!("{}:{}", path.display(), n + 1);
        let value: Value =
            yanimoji::input::json::parse(line).with_context(|| format!("{}: not JSON", at()))?;
        let (frame, parsed) =
            parse_frame(&value, weights_key).map_err(|e| anyhow::anyhow!("{}: {e}", at()))?;
        if frames.insert(frame, parsed).is_some() {
            bail!("{}: frame {frame} appears twice", at());
        }
    }
    if frames.is_empty() {
        bail!("{}: no frames", path.display());
    }
    Ok(frames)
}

/// Runs `score`.
pub fn run(args: &ScoreArgs) -> anyhow::Result<Outcome> {
    let inputs = [
        ("--truth", args.truth.as_path()),
        ("--weights", args.weights.as_path()),
        ("--avatar", args.avatar.as_path()),
    ];
    let outputs: Vec<(&str, &Path)> = args.json.as_deref().map(|p| ("--json", p)).into_iter().collect();
    distinct::check_text(&inputs, &[], &outputs)?;
    let truth = read(&args.truth, "truth")?;
    let mapped = read(&args.weights, "weights")?;
    let start = truth.values().map(|f| f.t_s).fold(f64::INFINITY, f64::min);
    let avatar = avatar::load(&args.avatar)?;
    let table = observability::observability(&avatar).with_context(|| {
        format!("{}: no landmark anchors, so no observability table", args.avatar.display())
    })?;
    let classes = table.classes();
    let mut samples = Vec::new();
    let mut unmapped = 0;
    for (frame, answer) in &truth {
        if args.after_lead_in && answer.t_s < start + yanimoji::mapper::calibration::WINDOW_S {
            continue;
        }
        let Some(got) = mapped.get(frame) else {
            unmapped += 1;
            continue;
        };
        let params = FaceParams { weights: answer.weights, pose: answer.pose, ..FaceParams::default() };
        let landmarks = Landmarks::new([glam::Vec2::ZERO; 68]).expect("zeros are finite");
        samples.push(SampleResult { params, landmarks, weights: got.weights, pose: got.pose });
    }
    let strays = mapped.keys().filter(|f| !truth.contains_key(f)).count();
    if samples.is_empty() {
        bail!(
            "{} and {}: no frame number in common (after the lead-in: {})",
            args.truth.display(),
            args.weights.display(),
            args.after_lead_in
        );
    }
    let result = report::roundtrip::summarise("scored map output", &classes, samples);
    // The table goes to standard error when the JSON takes standard output.
    if args.json.as_deref().is_some_and(atomic::is_stdout) {
        eprint!("{}", report::table::text(&result));
    } else {
        print!("{}", report::table::text(&result));
    }
    if unmapped > 0 || strays > 0 {
        eprintln!(
            "note: {unmapped} truth frame(s) have no mapped frame (skipped by map) and {strays} mapped frame(s) \
             have no truth; both left out"
        );
    }
    if let Some(path) = &args.json {
        let mut json = serde_json::to_vec_pretty(&result)?;
        json.push(b'\n');
        atomic::write(path, &json)?;
    }
    Ok(Outcome::Ok)
}
