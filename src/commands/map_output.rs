//! Where `yanimoji map` writes: the weights in the layout `--format` names and, with
//! `--save-calibration`, the calibration, staged together so both land or neither does.

use std::path::Path;

use anyhow::Context;
use serde::Serialize;

use yanimoji::blendshape::Weights;
use yanimoji::output::atomic;
use yanimoji::output::curves::{arkit_json, livelink, CurveFrame};

use super::map_args::{MapArgs, OutputFormat};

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

/// Writes the mapped frames to `--out` and `calibration` (if asked for) to `--save-calibration`.
pub(super) fn write(
    args: &MapArgs,
    mapped: &[CurveFrame],
    calibration: Option<String>,
) -> anyhow::Result<()> {
    let fps = match args.timecode_fps {
        Some(0) => anyhow::bail!("--timecode-fps 0: the rate must be at least 1 frame a second"),
        Some(fps) => fps,
        None => input_rate(mapped),
    };
    // Both outputs are staged before either is renamed into place: all or nothing.
    let weights = atomic::stage(&args.out, |w| match args.format {
        OutputFormat::Jsonl => write_jsonl(w, mapped),
        OutputFormat::LivelinkCsv => livelink::write(w, mapped, fps),
        OutputFormat::ArkitJson => arkit_json::write(w, mapped),
    })?;
    let Some(path) = &args.save_calibration else {
        return Ok(weights.commit()?);
    };
    let text = calibration.with_context(|| no_calibration(path))?;
    let calibration = atomic::stage(path, |w| w.write_all(text.as_bytes()))?;
    weights.commit()?;
    calibration.commit()?;
    Ok(())
}

fn no_calibration(path: &Path) -> String {
    format!("--save-calibration {}: no calibration was made (a single frame has no lead-in)", path.display())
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
