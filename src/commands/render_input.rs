//! `yanimoji render`'s input parsing: the text of flags and sequence files become checked values
//! (sizes, vectors, shards, weights, output formats), with messages that name the flag.

use std::path::Path;

use anyhow::{bail, ensure, Context};
use glam::Vec3;

use yanimoji::avatar::{Avatar, MorphWeights};
use yanimoji::input::{read_text, Cap};
use yanimoji::{Blendshape, Weights};

/// Largest accepted image edge, pixels.
const MAX_EDGE_PX: u32 = 16_384;
/// Largest accepted pixel count of one image: 16 Mi pixels (4096×4096). A film holds about
/// 48 bytes per pixel (beauty, depth, normal, albedo, id), so this is about 800 MB; 8192×8192
/// would be 3.2 GB.
pub(super) const MAX_PIXELS: u64 = 1 << 24;

/// The output file's format, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Format {
    /// 8-bit sRGB PNG.
    Png,
    /// Linear OpenEXR with AOVs.
    Exr,
}

pub(super) fn parse_vec3(flag: &str, text: &str) -> anyhow::Result<Vec3> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let values: Vec<f32> =
        parts.iter().filter_map(|p| p.parse::<f32>().ok()).filter(|v| v.is_finite()).collect();
    ensure!(parts.len() == 3 && values.len() == 3, "--{flag} {text:?}: expected three numbers x,y,z");
    Ok(Vec3::new(values[0], values[1], values[2]))
}

pub(crate) fn parse_size(flag: &str, text: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .with_context(|| format!("{flag} {text:?}: expected WIDTHxHEIGHT, e.g. 512x512"))?;
    let (w, h): (u32, u32) = (
        w.trim().parse().with_context(|| format!("{flag} {text:?}: bad width"))?,
        h.trim().parse().with_context(|| format!("{flag} {text:?}: bad height"))?,
    );
    ensure!(w > 0 && h > 0, "{flag} {text:?}: width and height must be at least 1");
    ensure!(
        w <= MAX_EDGE_PX && h <= MAX_EDGE_PX && u64::from(w) * u64::from(h) <= MAX_PIXELS,
        "{flag} {text:?}: too large (at most {MAX_EDGE_PX} per edge and {MAX_PIXELS} pixels)"
    );
    Ok((w, h))
}

/// `--shard K/N`, or `--shard auto`: from a Slurm job array (`SLURM_ARRAY_TASK_ID` less
/// `SLURM_ARRAY_TASK_MIN`, of `SLURM_ARRAY_TASK_COUNT` or `MAX - MIN + 1` tasks) or a Kubernetes
/// Indexed Job (`JOB_COMPLETION_INDEX` of `--shard-count N`). `env` reads a variable.
pub(super) fn resolve_shard(
    text: &str,
    shard_count: Option<usize>,
    env: &dyn Fn(&str) -> Option<String>,
) -> anyhow::Result<(usize, usize)> {
    if text != "auto" {
        ensure!(shard_count.is_none(), "--shard-count goes with --shard auto (K/N already gives the count)");
        return parse_shard(text);
    }
    let number = |name: &str| -> anyhow::Result<Option<usize>> {
        env(name)
            .map(|v| {
                v.trim().parse::<usize>().with_context(|| format!("{name}={v:?}: not a non-negative integer"))
            })
            .transpose()
    };
    let shard = if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
        let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let count = match (shard_count, number("SLURM_ARRAY_TASK_COUNT")?, number("SLURM_ARRAY_TASK_MAX")?) {
            (Some(n), _, _) | (None, Some(n), _) => n,
            (None, None, Some(max)) if max >= min => max - min + 1,
            _ => bail!("--shard auto: SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor SLURM_ARRAY_TASK_MAX (or give --shard-count)"),
        };
        ensure!(id >= min, "--shard auto: SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}");
        (id - min, count)
    } else if let Some(index) = number("JOB_COMPLETION_INDEX")? {
        let count = shard_count
            .context("--shard auto: a Kubernetes Indexed Job (JOB_COMPLETION_INDEX) needs --shard-count N (the Job's completions)")?;
        (index, count)
    } else {
        bail!(
            "--shard auto: neither a Slurm job array (SLURM_ARRAY_TASK_ID) nor a Kubernetes Indexed Job \
             (JOB_COMPLETION_INDEX) is set"
        );
    };
    ensure!(
        shard.1 > 0 && shard.0 < shard.1,
        "--shard auto: task {} of {} is out of range",
        shard.0,
        shard.1
    );
    Ok(shard)
}

fn parse_shard(text: &str) -> anyhow::Result<(usize, usize)> {
    let parsed =
        text.split_once('/').and_then(|(k, n)| Some((k.trim().parse().ok()?, n.trim().parse().ok()?)));
    match parsed {
        Some((k, n)) if n > 0 && k < n => Ok((k, n)),
        _ => bail!("--shard {text:?}: expected K/N with 0 <= K < N"),
    }
}

/// `--weights` items: names go to the blendshapes, bare indices to `by_index`.
pub(super) fn parse_weights(text: &str) -> anyhow::Result<MorphWeights> {
    let mut names = Vec::new();
    let mut by_index = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        match item.split_once('=') {
            Some((key, value)) if key.trim().parse::<usize>().is_ok() => {
                let weight = yanimoji::input::number::parse_f32(value)
                    .with_context(|| format!("--weights: `{item}`: the weight is not a finite number"))?;
                let index: usize = key.trim().parse().unwrap_or(0);
                ensure!(
                    !by_index.iter().any(|&(i, _)| i == index),
                    "--weights: `{item}` sets target {index} again; give each target once"
                );
                by_index.push((index, weight));
            }
            _ => names.push(item),
        }
    }
    let blendshapes = Weights::parse_list(&names.join(",")).context("--weights")?;
    Ok(MorphWeights { blendshapes, by_index })
}

/// `--weights-file`'s JSON object: blendshape names (seed or ARKit) and, for any model's
/// targets, bare indices (`{"0": 1.0}`), as `--weights` takes them.
pub(super) fn weights_from_json(value: &serde_json::Value) -> anyhow::Result<MorphWeights> {
    // Anything but an object gets the blendshape parser's own message.
    let Some(object) = value.as_object() else { return Ok(Weights::from_json_value(value)?.into()) };
    let mut named = serde_json::Map::new();
    let mut by_index = Vec::new();
    for (key, weight) in object {
        match key.trim().parse::<usize>() {
            Ok(index) => {
                let weight = yanimoji::input::number::json_f32(weight)
                    .with_context(|| format!("target {index}: the weight is not a finite number"))?;
                by_index.push((index, weight));
            }
            Err(_) => {
                named.insert(key.clone(), weight.clone());
            }
        }
    }
    Ok(MorphWeights { blendshapes: Weights::from_json_value(&named.into())?, by_index })
}

/// The blendshapes `weights` moves (non-zero) that no morph target of `avatar` maps to.
pub(super) fn missing_blendshapes(avatar: &Avatar, weights: &Weights) -> Vec<Blendshape> {
    weights
        .nonzero()
        .map(|(shape, _)| shape)
        .filter(|&shape| !avatar.morph_targets().iter().any(|t| t.blendshape == Some(shape)))
        .collect()
}

/// Refuses weights the avatar cannot show: a non-zero blendshape weight with no target mapped to
/// it, or a target index no mesh has. `what` names the flag.
/// Checks weights as `synth` and the golden manifest do: every one in [0, 1] (a weight outside
/// extrapolates the morph targets into garbage geometry).
pub(super) fn check_weights_range(weights: &MorphWeights, what: &str) -> anyhow::Result<()> {
    if let Some((b, v)) = weights.blendshapes.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
        bail!("{what}: {b}={v} is outside [0, 1]");
    }
    if let Some((i, v)) = weights.by_index.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
        bail!("{what}: target {i}={v} is outside [0, 1]");
    }
    Ok(())
}

/// Checks head angles from the command line: finite, within ±180°.
pub(super) fn check_angles(angles: &[(&str, f32)]) -> anyhow::Result<()> {
    for (flag, angle) in angles {
        ensure!(
            angle.is_finite() && angle.abs() <= 180.0,
            "{flag} {angle}: must be a finite angle within ±180°"
        );
    }
    Ok(())
}

pub(super) fn check_weights_fit(avatar: &Avatar, weights: &MorphWeights, what: &str) -> anyhow::Result<()> {
    let targets = avatar.morph_targets();
    let names = || {
        let names: Vec<String> = targets.iter().map(|t| format!("{} {}", t.index, t.name)).collect();
        if names.is_empty() {
            "it has no morph targets".to_owned()
        } else {
            format!("its targets: {}", names.join(", "))
        }
    };
    if let Some(&(index, _)) = weights.by_index.iter().find(|(i, _)| !targets.iter().any(|t| t.index == *i)) {
        bail!("{what}: {} has no morph target {index} ({})", avatar.source().display(), names());
    }
    let missing: Vec<String> =
        missing_blendshapes(avatar, &weights.blendshapes).iter().map(ToString::to_string).collect();
    if !missing.is_empty() {
        bail!(
            "{what}: {} has no morph target for {} ({})",
            avatar.source().display(),
            missing.join(", "),
            names()
        );
    }
    Ok(())
}

pub(super) fn output_format(path: &Path) -> anyhow::Result<Format> {
    match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("png") => Ok(Format::Png),
        Some("exr") => Ok(Format::Exr),
        _ => bail!("--out {}: the extension must be .png or .exr", path.display()),
    }
}

pub(super) fn check_directory(dir: &Path, what: &str) -> anyhow::Result<()> {
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    ensure!(!dir.exists() || dir.is_dir(), "{what}: {} is not a directory", dir.display());
    ensure!(dir.is_dir(), "{what}: directory {} does not exist", dir.display());
    Ok(())
}

pub(super) use yanimoji::input::sequence::SequenceFrame;

pub(super) fn read_sequence(path: &Path) -> anyhow::Result<Vec<SequenceFrame>> {
    let text = read_text(path, Cap::Text).with_context(|| format!("--sequence {}", path.display()))?;
    let mut frames = Vec::new();
    for (line_no, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let frame = yanimoji::input::sequence::parse_line(line)
            .map_err(|problem| anyhow::anyhow!("{}:{}: {problem}", path.display(), line_no + 1))?;
        frames.push(frame);
    }
    ensure!(!frames.is_empty(), "--sequence {}: no frames", path.display());
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env_of<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| pairs.iter().find(|(k, _)| *k == name).map(|(_, v)| (*v).to_owned())
    }

    #[test]
    fn shard_auto_reads_slurm_and_kubernetes() {
        let slurm = env_of(&[("SLURM_ARRAY_TASK_ID", "7"), ("SLURM_ARRAY_TASK_COUNT", "10")]);
        assert_eq!(resolve_shard("auto", None, &slurm).unwrap(), (7, 10));
        let ranged = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "12"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_MAX", "19"),
        ]);
        assert_eq!(resolve_shard("auto", None, &ranged).unwrap(), (2, 10));
        let k8s = env_of(&[("JOB_COMPLETION_INDEX", "3")]);
        assert_eq!(resolve_shard("auto", Some(8), &k8s).unwrap(), (3, 8));
        assert!(resolve_shard("auto", None, &k8s).unwrap_err().to_string().contains("--shard-count"));
        let none = env_of(&[]);
        let err = resolve_shard("auto", Some(4), &none).unwrap_err().to_string();
        assert!(err.contains("SLURM_ARRAY_TASK_ID") && err.contains("JOB_COMPLETION_INDEX"), "{err}");
        assert!(resolve_shard("auto", Some(4), &env_of(&[("JOB_COMPLETION_INDEX", "4")])).is_err());
        assert!(resolve_shard("auto", None, &env_of(&[("SLURM_ARRAY_TASK_ID", "x")])).is_err());
        assert_eq!(resolve_shard("1/3", None, &none).unwrap(), (1, 3));
        assert!(resolve_shard("1/3", Some(3), &none).is_err());
    }
}
