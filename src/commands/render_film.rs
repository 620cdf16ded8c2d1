//! One film of `yanimoji render`: rendered with a progress bar (on a terminal, after a second),
//! written as PNG or EXR.

use std::io::IsTerminal;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::render_input::Format;
use yanimoji::output::exr::{self, ExrPrecision};
use yanimoji::output::png::{self, Channels, Tonemap};
use yanimoji::render::{Film, Frame, Renderer};

/// How frames are written.
pub(super) struct Writer {
    pub(super) tonemap: Tonemap,
    pub(super) precision: ExrPrecision,
    pub(super) channels: Channels,
}

impl Writer {
    pub(super) fn write(&self, film: &Film, path: &Path, format: Format) -> anyhow::Result<()> {
        match format {
            Format::Png => png::write(path, film, self.tonemap, self.channels)?,
            Format::Exr => exr::write(path, film, self.precision)?,
        }
        Ok(())
    }
}

/// Renders with a progress bar on stderr that appears only on a terminal and only once the
/// render has taken a second.
pub(super) fn render_with_progress(
    renderer: &mut Renderer<'_>,
    frame: &Frame<'_>,
    label: &str,
) -> anyhow::Result<Film> {
    let bar = ProgressBar::hidden();
    let interactive = std::io::stderr().is_terminal();
    let shown = AtomicBool::new(false);
    let start = Instant::now();
    let progress = |done: usize, total: usize| {
        if interactive && start.elapsed().as_secs_f32() > 1.0 && !shown.swap(true, Ordering::Relaxed) {
            bar.set_style(
                ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} tiles, {eta} left")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar.set_message(label.to_string());
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let film = renderer.render(frame, Some(&progress))?;
    bar.finish_and_clear();
    Ok(film)
}
