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
mod map_build;
mod map_output;
pub mod render;
mod render_input;
mod render_preview;
pub mod roundtrip;
pub mod score;
pub mod sheet;
pub mod synth;

use crate::cli::{Cli, Command};

/// How a command that did not fail ended; the process exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Everything as expected (exit 0).
    Ok = 0,
    /// The command ran, but found differences (exit 1), as `golden check` does.
    Differences = 1,
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<Outcome> {
    match cli.command {
        Command::Animate(args) => animate::run(args),
        Command::Avatar(command) => avatar::run(command),
        Command::Render(args) => render::run(*args),
        Command::Detect(args) => detect::run(args),
        Command::Map(args) => map::run(args),
        Command::Synth(args) => synth::run(args),
        Command::Roundtrip(args) => roundtrip::run(args),
        Command::Fit(args) => fit::run(args),
        Command::FitDetector(args) => fit_detector::run(args),
        Command::Score(args) => score::run(&args),
        Command::Sheet(args) => sheet::run(args),
        Command::Golden(command) => golden::run(command),
        Command::Completions { shell } => install::completions(shell),
        Command::Manpage { out } => install::manpages(&out),
    }
}
