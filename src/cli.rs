//! The command line: clap derive types and the dispatch to each command's `run` (each command's flags
//! live beside its code in `commands/`).

use clap::{CommandFactory, Parser, Subcommand};

use crate::commands::{
    self, animate, avatar, detect, fit, fit_detector, golden, install, map, render, roundtrip,
    roundtrip_animation, score, sheet, synth, Outcome,
};

/// Facial landmarks to avatar expressions, with a synthetic face generator, a BVH ray tracer and
/// golden-image tests.
#[derive(Debug, Parser)]
#[command(name = "yanimoji", version, about)]
pub struct Cli {
    /// Let a glTF avatar's buffer and image URIs leave its folder (`..`, absolute paths); by
    /// default they are confined to it, so a downloaded avatar cannot read other files.
    #[arg(long, global = true)]
    pub allow_outside_uris: bool,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Build, inspect or validate glTF avatars.
    #[command(subcommand)]
    Avatar(commands::avatar::AvatarCommand),
    /// Ray-trace a morphed, posed avatar to PNG or EXR (one frame, or a sharded sequence).
    Render(Box<commands::render::RenderArgs>),
    /// Find 68 landmarks on photographs or renders (dlib's face detector and shape predictor).
    Detect(commands::detect::DetectArgs),
    /// Map landmarks to blendshape weights and head pose (the seed mapper).
    Map(commands::map::MapArgs),
    /// Synthetic 68-point landmark frames with exact ground truth (weights, pose, identity).
    Synth(commands::synth::SynthArgs),
    /// Generate samples with known truth, map them, and report the error per blendshape.
    Roundtrip(commands::roundtrip::RoundtripArgs),
    /// Write the avatar with a take (map's weights or synth's truth, and the head pose) as a glTF animation.
    Animate(commands::animate::AnimateArgs),
    /// Fit the seed mapper's profile (θ and bias C, seed §4) on generated samples.
    Fit(commands::fit::FitArgs),
    /// Score `map` output against a `synth` file's truth: the round-trip table and summary.
    Score(commands::score::ScoreArgs),
    /// Fit the solver's detector profile from saved round-trip detections: how the detector sees the avatar.
    FitDetector(commands::fit_detector::FitDetectorArgs),
    /// Render an expression sheet (every blendshape, the presets, or a round trip).
    Sheet(commands::sheet::SheetArgs),
    /// Golden-image regression tests: check against the blessed images, or bless new ones.
    #[command(subcommand)]
    Golden(commands::golden::GoldenCommand),
    /// Print a shell completion script (e.g. `yanimoji completions bash > /etc/bash_completion.d/yanimoji`).
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Write man pages (yanimoji.1 and one per command) into a directory.
    Manpage {
        /// The directory (must exist).
        #[arg(long)]
        out: std::path::PathBuf,
    },
}

impl Cli {
    /// Runs the parsed command line.
    pub fn run(self) -> anyhow::Result<Outcome> {
        match self.command {
            Command::Animate(args) => animate::run(args),
            Command::Avatar(command) => avatar::run(command),
            Command::Render(args) => render::run(*args),
            Command::Detect(args) => detect::run(args),
            Command::Map(args) => map::run(args),
            Command::Synth(args) => synth::run(args),
            Command::Roundtrip(args) => match (&args.sequence, &args.animation) {
                (Some(sequence), Some(animation)) => roundtrip_animation::run(&args, sequence, animation),
                _ => roundtrip::run(args),
            },
            Command::Fit(args) => fit::run(args),
            Command::FitDetector(args) => fit_detector::run(args),
            Command::Score(args) => score::run(&args),
            Command::Sheet(args) => sheet::run(args),
            Command::Golden(command) => golden::run(command),
            Command::Completions { shell } => install::completions(shell, Cli::command()),
            Command::Manpage { out } => install::manpages(&out, Cli::command()),
        }
    }
}
