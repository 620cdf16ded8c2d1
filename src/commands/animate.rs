//! `yanimoji animate`: weights and poses over time (`map`'s JSON Lines, or `synth`'s `truth` and
//! `pose`) → the avatar's `.glb` with the take as one glTF animation.

use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context};
use clap::Args;
use serde::Deserialize;

use super::Outcome;
use yanimoji::avatar::animate::{animate, Keyframe};
use yanimoji::output::atomic;
use yanimoji::{HeadPose, Weights};

/// Flags of `yanimoji animate`.
#[derive(Debug, Args)]
pub struct AnimateArgs {
    /// JSON Lines, one keyframe a line: `t` (seconds, increasing, >= 0), `weights` (as `map`
    /// writes them) or `truth` (as `synth` writes them), and optionally `pose`.
    #[arg(long = "in")]
    pub input: PathBuf,
    /// The avatar to animate (a .glb).
    #[arg(long, default_value = yanimoji::avatar::BUNDLED_PATH)]
    pub avatar: PathBuf,
    /// The animation's name.
    #[arg(long, default_value = "take")]
    pub name: String,
    /// Output .glb.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Deserialize)]
struct Line {
    t: Option<f64>,
    #[serde(default)]
    weights: Option<serde_json::Value>,
    #[serde(default)]
    truth: Option<serde_json::Value>,
    #[serde(default)]
    pose: Option<HeadPose>,
}

/// The input's keyframes, each problem located by `file:line`.
fn read_keys(path: &Path) -> anyhow::Result<Vec<Keyframe>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("--in {}", path.display()))?;
    let mut keys: Vec<Keyframe> = Vec::new();
    for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let at = || format!("{}:{}", path.display(), i + 1);
        let line: Line = serde_json::from_str(line).with_context(at)?;
        let t_s = line.t.with_context(|| format!("{}: missing `t`", at()))?;
        ensure!(t_s.is_finite() && t_s >= 0.0, "{}: t = {t_s}: keyframe times must be finite and >= 0", at());
        if let Some(last) = keys.last() {
            ensure!(
                (t_s as f32) > (last.t_s as f32),
                "{}: t = {t_s} does not increase (previous: {})",
                at(),
                last.t_s
            );
        }
        let weights = match line.weights.as_ref().or(line.truth.as_ref()) {
            Some(value) => Weights::from_json_value(value).with_context(at)?,
            None => bail!("{}: the line has neither `weights` nor `truth`", at()),
        };
        let pose = line.pose.unwrap_or_default();
        ensure!(
            [pose.yaw, pose.pitch, pose.roll].iter().all(|a| a.is_finite() && a.abs() <= 360.0)
                && pose.translation.is_finite(),
            "{}: pose: angles must be finite degrees within ±360, the translation finite",
            at()
        );
        keys.push(Keyframe { t_s, weights, pose });
    }
    ensure!(!keys.is_empty(), "--in {}: no keyframes", path.display());
    Ok(keys)
}

/// Runs `yanimoji animate`.
pub fn run(args: AnimateArgs) -> anyhow::Result<Outcome> {
    ensure!(
        args.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb")),
        "--out {}: the extension must be .glb",
        args.out.display()
    );
    let keys = read_keys(&args.input)?;
    let avatar = yanimoji::avatar::load(&args.avatar).context("--avatar")?;
    let glb = animate(&args.avatar, &avatar, &keys, &args.name).context("--avatar")?;
    atomic::write(&args.out, &glb)?;
    eprintln!(
        "animated {} keyframe(s), {:.3} s, from {} onto {} in {}",
        keys.len(),
        keys.last().map_or(0.0, |k| k.t_s) - keys[0].t_s,
        args.input.display(),
        args.avatar.display(),
        args.out.display()
    );
    Ok(Outcome::Ok)
}
