//! Video out through `ffmpeg`: raw RGBA frames piped to its standard input, H.264 in whatever
//! container the file's extension names, written beside the target and renamed into place, so a
//! failed encode leaves nothing under the target's name.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use super::animation::Frames;

/// The `ffmpeg` executable on `PATH`, if any.
#[must_use]
pub fn find_ffmpeg() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|dir| dir.join("ffmpeg")).find(|p| p.is_file())
}

/// What to tell someone without `ffmpeg`.
pub const INSTALL_HINT: &str =
    "ffmpeg is not on PATH; install it (Debian/Ubuntu: `sudo apt-get install ffmpeg`) or write --animation FILE.png/.gif instead";

/// Encodes `frames` to `path` with `ffmpeg` at `fps` frames a second (yuv420p, dimensions padded to
/// even, as H.264 players need).
///
/// # Errors
/// No `ffmpeg`, it failed (its last lines of output are in the message), or the rename failed.
pub fn write(path: &Path, frames: &Frames, fps: f64) -> Result<(), String> {
    let ffmpeg = find_ffmpeg().ok_or(INSTALL_HINT)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let extension =
        path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_else(|| "mp4".into());
    let temp = dir.join(format!(".{name}.{}.tmp.{extension}", std::process::id()));
    // Registered before ffmpeg creates it, so SIGINT/SIGTERM during the encode remove it too.
    super::temporaries::track(&temp);
    let result = encode(&ffmpeg, &temp, frames, fps).and_then(|()| {
        super::temporaries::finish_tracked(&temp, Some(path)).map_err(|e| format!("{}: {e}", path.display()))
    });
    if result.is_err() {
        let _ = super::temporaries::finish_tracked(&temp, None);
    }
    result
}

fn encode(ffmpeg: &Path, out: &Path, frames: &Frames, fps: f64) -> Result<(), String> {
    let size = format!("{}x{}", frames.width_px, frames.height_px);
    let mut child = Command::new(ffmpeg)
        .args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgba", "-s", &size])
        .args(["-r", &format!("{fps}"), "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"])
        .args(["-c:v", "libx264", "-pix_fmt", "yuv420p"])
        .arg(out)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot run {}: {e}", ffmpeg.display()))?;
    let fed = child
        .stdin
        .take()
        .map_or(Ok(()), |mut stdin| frames.rgba.iter().try_for_each(|f| stdin.write_all(f)));
    let output = child.wait_with_output().map_err(|e| format!("ffmpeg: {e}"))?;
    if !output.status.success() || fed.is_err() {
        let log = String::from_utf8_lossy(&output.stderr);
        let tail: Vec<&str> = log.lines().rev().take(5).collect();
        return Err(format!(
            "ffmpeg failed ({}): {}",
            output.status,
            tail.into_iter().rev().collect::<Vec<_>>().join(" / ")
        ));
    }
    Ok(())
}
