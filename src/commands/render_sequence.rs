//! `yanimoji render --sequence`: a shard of a sequence's frames, each with its own weights, pose,
//! identity and camera, into numbered files and the previews, resuming where a killed run stopped.

use std::path::Path;

use anyhow::Context;

use super::render_film::{render_with_progress, Writer};
use super::render_input::{missing_blendshapes, Format, SequenceFrame};
use super::render_preview::Preview;
use yanimoji::avatar::Avatar;
use yanimoji::face::Generator;
use yanimoji::render::{Frame, Renderer};
use yanimoji::Blendshape;

/// A sequence made for another avatar may move blendshapes this one lacks: said once, then
/// rendered without them.
pub(super) fn warn_of_missing_targets(avatar: &Avatar, frames: &[SequenceFrame]) {
    let mut missing: Vec<Blendshape> =
        frames.iter().flat_map(|f| missing_blendshapes(avatar, &f.weights.blendshapes)).collect();
    missing.sort_by_key(|shape| *shape as usize);
    missing.dedup();
    if !missing.is_empty() {
        let names: Vec<String> = missing.iter().map(ToString::to_string).collect();
        eprintln!(
            "warning: --sequence: {} has no morph targets for {} (their weights are left out)",
            avatar.source().display(),
            names.join(", ")
        );
    }
}

/// What a sequence render needs beside the renderer and its outputs.
pub(super) struct SequenceJob<'a> {
    /// The face model, when a frame carries an identity or a camera.
    pub(super) generator: Option<&'a Generator>,
    /// `--size`, which overrides a frame camera's own.
    pub(super) size_flag: Option<(u32, u32)>,
    /// Frames render through their own cameras (no `--camera-pos` or `--gltf-camera` given).
    pub(super) frame_cameras: bool,
    /// `--out`: the folder the frame files go to (none: previews only).
    pub(super) out: Option<&'a Path>,
    /// `--skip-existing`: frames already in `out` are not rendered again.
    pub(super) skip_existing: bool,
    /// This shard `k` of `n`.
    pub(super) shard: (usize, usize),
    /// The frame files' format.
    pub(super) format: Format,
}

/// Renders this shard's frames of `frames` into `--out` (unless `--skip-existing` finds them
/// there) and the previews. One BVH build, then a refit per frame (same topology; see
/// benches/render.rs).
pub(super) fn render_sequence(
    frames: &[SequenceFrame],
    renderer: &mut Renderer<'_>,
    writer: &Writer,
    preview: &mut Preview,
    job: &SequenceJob<'_>,
) -> anyhow::Result<()> {
    let (k, n) = job.shard;
    let mut skipped = 0;
    if job.skip_existing {
        if let Some(dir) = job.out {
            let removed = remove_stale_temporaries(dir, frames.len(), (k, n))?;
            if removed > 0 {
                eprintln!("removed {removed} temporary file(s) a killed run left in {}", dir.display());
            }
        }
    }
    for (index, frame) in frames.iter().enumerate().filter(|(i, _)| i % n == k) {
        if let (true, Some(dir)) = (job.skip_existing, job.out) {
            if image::open(dir.join(frame_name(index))).is_ok() {
                skipped += 1;
                continue;
            }
        }
        let camera = match (&frame.camera, job.generator, job.frame_cameras) {
            (Some(record), Some(generator), true) => {
                let camera = record
                    .to_camera(generator.camera().world_from_camera)
                    .map_err(|problem| anyhow::anyhow!("--sequence: frame {index}: {problem}"))?;
                match job.size_flag {
                    Some((w, h)) => camera.with_size(w, h),
                    None => camera,
                }
            }
            _ => *renderer.camera(),
        };
        let warp =
            job.generator.filter(|_| !frame.identity.is_neutral()).map(|g| g.identity_warp(&frame.identity));
        let frame = Frame::new(&frame.weights).posed(frame.pose).warped(warp.as_ref()).through(camera);
        let film = render_with_progress(renderer, &frame, &format!("frame {index}"))?;
        if let Some(dir) = job.out {
            writer.write(&film, &dir.join(frame_name(index)), job.format)?;
        }
        preview.push(&film)?;
    }
    if skipped > 0 {
        eprintln!("skipped {skipped} existing frame(s) (--skip-existing)");
    }
    Ok(())
}

/// A sequence frame's file name.
fn frame_name(index: usize) -> String {
    format!("frame_{index:05}.png")
}

/// Deletes the atomic writer's temporary files (`.frame_NNNNN.png.PID.tmp`) of this shard's
/// frames in `dir`: a killed run leaves them behind. Other shards' files are left alone, as
/// those shards may still be running. Returns how many were removed.
fn remove_stale_temporaries(dir: &Path, frames: usize, (k, n): (usize, usize)) -> anyhow::Result<usize> {
    let mut removed = 0;
    let entries = std::fs::read_dir(dir).with_context(|| format!("--out {}", dir.display()))?;
    for entry in entries.filter_map(Result::ok) {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(".frame_") else { continue };
        let index = rest.get(..5).and_then(|d| d.parse::<usize>().ok());
        let ours = index.is_some_and(|i| i < frames && i % n == k);
        if ours && rest[5..].starts_with(".png.") && name.ends_with(".tmp") {
            std::fs::remove_file(entry.path()).with_context(|| format!("{}", entry.path().display()))?;
            removed += 1;
        }
    }
    Ok(removed)
}
