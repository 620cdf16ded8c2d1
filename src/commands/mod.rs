//! One file per subcommand: flags → library calls → files. Nothing in the library depends on this.

pub mod animate;
pub mod avatar;
pub mod avatar_info;
pub mod detect;
pub mod fit;
pub mod fit_detector;
pub mod golden;
pub mod install;
pub mod map;
mod map_args;
mod map_build;
mod map_output;
pub mod render;
mod render_film;
mod render_input;
mod render_preview;
mod render_sequence;
pub mod roundtrip;
pub mod roundtrip_animation;
pub mod score;
pub mod sheet;
pub mod synth;

/// How a command that did not fail ended; the process exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Everything as expected (exit 0).
    Ok = 0,
    /// The command ran, but found differences (exit 1), as `golden check` does.
    Differences = 1,
}

/// Prints a command's one-line summary: to standard error when its output itself goes to
/// standard output (`--out -`), else to standard output.
pub(crate) fn say(out: &std::path::Path, line: &str) {
    if yanimoji::output::atomic::is_stdout(out) {
        eprintln!("{line}");
    } else {
        println!("{line}");
    }
}

/// A saved-detections file (`roundtrip --save-detections`), read within the text cap and parsed;
/// errors name the file.
pub(crate) fn read_saved_detections(
    path: &std::path::Path,
) -> anyhow::Result<yanimoji::report::detections::SavedDetections> {
    use anyhow::Context;
    let text = yanimoji::input::bounded::read_text(path, yanimoji::input::bounded::Cap::Text)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    yanimoji::report::detections::SavedDetections::from_json_lines(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// The `--box-jitter K` flag's setting, refused past the largest grid.
pub(crate) fn box_jitter(steps: u32) -> anyhow::Result<yanimoji::detect::BoxJitter> {
    use yanimoji::detect::BoxJitter;
    anyhow::ensure!(
        steps <= BoxJitter::MAX_STEPS,
        "--box-jitter {steps}: at most {} ({} predictions per face)",
        BoxJitter::MAX_STEPS,
        BoxJitter::new(BoxJitter::MAX_STEPS).predictions()
    );
    Ok(BoxJitter::new(steps))
}
