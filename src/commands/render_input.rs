//! `yanimoji render`'s input parsing: the text of flags and sequence files become checked values
//! (sizes, vectors, shards, weights, output formats), with messages that name the flag.

use std::path::Path;

use anyhow::{bail, ensure, Context};
use glam::Vec3;

use yanimoji::avatar::{Avatar, MorphWeights};
use yanimoji::camera::CameraRecord;
use yanimoji::landmark_model::Identity;
use yanimoji::mapper::weights_input;
use yanimoji::{Blendshape, HeadPose, Weights};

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

/// The blendshapes `weights` moves (non-zero) that no morph target of `avatar` maps to.
pub(super) fn missing_blendshapes(avatar: &Avatar, weights: &Weights) -> Vec<Blendshape> {
    weights
        .nonzero()
        .map(|(shape, _)| shape)
        .filter(|&shape| !avatar.morph_targets().iter().any(|t| t.blendshape == Some(shape)))
        .collect()
}

/// Checks weights as `synth` and the golden manifest do: every one in [0, 1]. `what` names the
/// flag.
pub(super) fn check_weights_range(weights: &MorphWeights, what: &str) -> anyhow::Result<()> {
    weights.check_unit_range().with_context(|| what.to_owned())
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

/// Refuses weights the avatar cannot show: a non-zero blendshape weight with no target mapped to
/// it, or a target index no mesh has. `what` names the flag.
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

/// One frame of a `--sequence`: what to morph, how to pose and warp it, and (for `synth` output)
/// the camera its landmarks were projected with.
pub(super) struct SequenceFrame {
    /// The line's `t` in seconds, when given and finite.
    pub t_s: Option<f64>,
    pub weights: MorphWeights,
    pub pose: HeadPose,
    pub identity: Identity,
    pub camera: Option<CameraRecord>,
}

/// The frames of a `--sequence` file (see [`weights_input::read`]), head angles within ±180°.
pub(super) fn read_sequence(path: &Path) -> anyhow::Result<Vec<SequenceFrame>> {
    let frames = weights_input::read(path).context("--sequence")?;
    frames
        .into_iter()
        .map(|f| {
            let pose = f.pose;
            ensure!(
                [pose.yaw, pose.pitch, pose.roll].iter().all(|a| a.abs() <= 180.0),
                "{}:{}: pose: angles must be finite and within ±180°, the translation finite",
                path.display(),
                f.line
            );
            let weights = MorphWeights::from(f.weights.unwrap_or(Weights::NEUTRAL));
            let t_s = f.t_s.filter(|t| t.is_finite());
            Ok(SequenceFrame { t_s, weights, pose, identity: f.identity, camera: f.camera })
        })
        .collect()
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
