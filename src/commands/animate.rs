//! `yanimoji animate`: weights and poses over time (`map`'s JSON Lines, or `synth`'s `truth` and
//! `pose`) → the avatar's `.glb` with the take as one glTF animation.

use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context};
use clap::Args;

use super::Outcome;
use yanimoji::avatar::animate::{animate, Keyframe};
use yanimoji::mapper::weights_input;
use yanimoji::output::atomic;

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

/// The input's keyframes (see [`weights_input::read`]): each needs `t` (finite, >= 0, increasing)
/// and `weights` or `truth`; problems are located by `file:line`.
fn read_keys(path: &Path) -> anyhow::Result<Vec<Keyframe>> {
    let frames = weights_input::read(path).context("--in")?;
    let mut keys: Vec<Keyframe> = Vec::new();
    for frame in frames {
        let at = || format!("{}:{}", path.display(), frame.line);
        let t_s = frame.t_s.with_context(|| format!("{}: missing `t`", at()))?;
        ensure!(t_s.is_finite() && t_s >= 0.0, "{}: t = {t_s}: keyframe times must be finite and >= 0", at());
        if let Some(last) = keys.last() {
            ensure!(
                (t_s as f32) > (last.t_s as f32),
                "{}: t = {t_s} does not increase (previous: {})",
                at(),
                last.t_s
            );
        }
        let Some(weights) = frame.weights else {
            bail!("{}: the line has neither `weights` nor `truth`", at());
        };
        keys.push(Keyframe { t_s, weights, pose: frame.pose });
    }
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
