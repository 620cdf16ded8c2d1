//! `yanimoji render --sequence`'s animated previews: `--animation FILE.png|.apng|.gif` and
//! `--video FILE` (through `ffmpeg`), collected frame by frame and written once at the end.

use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context};

use yanimoji::output::animation::{encode_apng, encode_gif, Frames};
use yanimoji::output::png::{Channels, Tonemap};
use yanimoji::output::{atomic, video};
use yanimoji::render::Film;

use super::render_input::check_directory;

/// The animation's encoding, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Apng,
    Gif,
}

/// What to write after the last frame.
pub(super) struct Preview {
    animation: Option<(PathBuf, Kind)>,
    video: Option<PathBuf>,
    fps: f64,
    channels: Channels,
    tonemap: Tonemap,
    frames: Option<Frames>,
}

/// The frames' rate: `flag`, else one over the median interval of `times`, else 30.
pub(super) fn frame_rate(flag: Option<f64>, times: &[Option<f64>]) -> anyhow::Result<f64> {
    if let Some(fps) = flag {
        ensure!(fps.is_finite() && fps > 0.0 && fps <= 1000.0, "--animation-fps {fps}: must be in (0, 1000]");
        return Ok(fps);
    }
    let mut intervals: Vec<f64> =
        times.windows(2).filter_map(|p| Some(p[1]? - p[0]?)).filter(|d| *d > 0.0).collect();
    intervals.sort_by(f64::total_cmp);
    Ok(intervals.get(intervals.len() / 2).map_or(30.0, |dt| (1.0 / dt).min(1000.0)))
}

impl Preview {
    /// Checks the flags before any rendering: extensions, directories, `ffmpeg` on PATH.
    pub(super) fn new(
        animation: Option<&Path>,
        video: Option<&Path>,
        fps: f64,
        channels: Channels,
        tonemap: Tonemap,
    ) -> anyhow::Result<Self> {
        let animation = animation
            .map(|path| {
                check_directory(path.parent().unwrap_or(Path::new(".")), "--animation")?;
                let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
                let kind = match extension.as_deref() {
                    Some("png" | "apng") => Kind::Apng,
                    Some("gif") => Kind::Gif,
                    _ => bail!("--animation {}: the extension must be .png, .apng or .gif", path.display()),
                };
                Ok((path.to_path_buf(), kind))
            })
            .transpose()?;
        if let Some(path) = video {
            check_directory(path.parent().unwrap_or(Path::new(".")), "--video")?;
            if video::find_ffmpeg().is_none() {
                bail!("--video {}: {}", path.display(), video::INSTALL_HINT);
            }
        }
        Ok(Self { animation, video: video.map(Path::to_path_buf), fps, channels, tonemap, frames: None })
    }

    /// Whether any preview is asked for.
    pub(super) fn wanted(&self) -> bool {
        self.animation.is_some() || self.video.is_some()
    }

    /// Keeps `film` as the next frame.
    pub(super) fn push(&mut self, film: &Film) -> anyhow::Result<()> {
        if !self.wanted() {
            return Ok(());
        }
        let delay_ms = (1000.0 / self.fps).round() as u32;
        let frames = self.frames.get_or_insert_with(|| Frames::new(film.width_px, film.height_px, delay_ms));
        frames.push(film, self.tonemap).map_err(|problem| anyhow::anyhow!("--animation: {problem}"))
    }

    /// Writes the animation and the video.
    pub(super) fn finish(self) -> anyhow::Result<()> {
        let Some(frames) = &self.frames else { return Ok(()) };
        if let Some((path, kind)) = &self.animation {
            let bytes = match kind {
                Kind::Apng => encode_apng(frames, self.channels),
                Kind::Gif => encode_gif(frames),
            };
            let bytes =
                bytes.map_err(|problem| anyhow::anyhow!("--animation {}: {problem}", path.display()))?;
            atomic::write(path, &bytes)?;
        }
        if let Some(path) = &self.video {
            video::write(path, frames, self.fps)
                .map_err(|problem| anyhow::anyhow!("--video {}: {problem}", path.display()))
                .context("the frames were rendered, the video was not written")?;
        }
        Ok(())
    }
}
