//! `yanimoji synth`: synthetic landmark frames with exact ground truth, as JSON Lines, `.pts` or
//! `face_recognition` JSON, with an optional PNG plot.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};

use yanimoji::face::presets::PresetParser;
use yanimoji::face::{self, sequence, Contour, FaceParams, Generator, Identity, Noise, Preset, Sequence};
use yanimoji::landmarks::LandmarksFormat;
use yanimoji::output::{atomic, distinct};
use yanimoji::Weights;

use super::Outcome;

/// Flags of `synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Number of frames; more than one makes a sequence (1 s neutral lead-in, then events).
    #[arg(long, default_value_t = 1)]
    frames: usize,
    /// Frames per second of a sequence.
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    fps: f32,
    /// Seed of everything random (identity, events, head motion, noise).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Fixed weights for every frame, `NAME=V,...` (seed or ARKit names, values in [0, 1]).
    #[arg(long, conflicts_with = "preset")]
    weights: Option<String>,
    /// A named expression for every frame.
    #[arg(long, value_parser = PresetParser)]
    preset: Option<Preset>,
    /// Fixed yaw for every frame, degrees (> 0: nose to image-right).
    #[arg(long, allow_negative_numbers = true)]
    yaw: Option<f32>,
    /// Fixed pitch for every frame, degrees (> 0: face tips down).
    #[arg(long, allow_negative_numbers = true)]
    pitch: Option<f32>,
    /// Fixed roll for every frame, degrees (> 0: counter-clockwise in the image).
    #[arg(long, allow_negative_numbers = true)]
    roll: Option<f32>,
    /// Gaussian landmark noise σ in pixels.
    #[arg(long, default_value_t = 0.0, conflicts_with = "noise_iod", allow_negative_numbers = true)]
    noise_px: f32,
    /// Gaussian landmark noise σ in units of the interocular (36–45) distance.
    #[arg(long, allow_negative_numbers = true)]
    noise_iod: Option<f32>,
    /// Face shape: the avatar as built, or one random identity (from the seed) for all frames.
    #[arg(long, value_enum, default_value_t = IdentityChoice::Neutral)]
    identity: IdentityChoice,
    /// Jaw points 0–16 on their anchors or on the visible outline.
    #[arg(long, value_enum, default_value_t = ContourChoice::Anchored)]
    contour: ContourChoice,
    /// Output file; `-` is standard output.
    #[arg(long, default_value = "-")]
    out: PathBuf,
    /// Output format; pts and face_recognition hold a single frame.
    #[arg(long, value_enum, default_value_t = Format::Jsonl)]
    format: Format,
    /// Also draw the last frame's landmarks to this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// The avatar whose geometry makes the landmarks.
    #[arg(long, default_value = yanimoji::avatar::BUNDLED_PATH)]
    avatar: PathBuf,
}

/// `--identity`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum IdentityChoice {
    /// The avatar as built.
    Neutral,
    /// A random identity from the seed.
    Random,
}

/// `--contour`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ContourChoice {
    /// Jaw points on their surface anchors.
    Anchored,
    /// Jaw points on the visible outline of the posed head.
    Silhouette,
    /// Jaw points on the face's outline as iBUG 300-W annotates it (the silhouette, and on the
    /// near side of a turned head the face's end before the ear), spread evenly along it.
    Outline,
}

/// `--format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// JSON Lines, one frame per line.
    Jsonl,
    /// iBUG `.pts` (one frame).
    Pts,
    /// `face_recognition`'s named groups as JSON (one frame).
    #[value(name = "face_recognition")]
    FaceRecognition,
}

fn weights_from(args: &SynthArgs) -> anyhow::Result<Option<Weights>> {
    let weights = match (&args.weights, &args.preset) {
        (Some(list), _) => Some(Weights::parse_list(list).context("--weights")?),
        (None, Some(preset)) => Some(preset.weights()),
        (None, None) => None,
    };
    if let Some(w) = &weights {
        if let Some((b, v)) = w.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
            bail!("--weights: {b}={v} is outside [0, 1]");
        }
    }
    Ok(weights)
}

fn noise_from(args: &SynthArgs) -> anyhow::Result<Noise> {
    let noise = match args.noise_iod {
        Some(s) => Noise::Interocular(s),
        None if args.noise_px == 0.0 => Noise::None,
        None => Noise::Pixels(args.noise_px),
    };
    noise.validated().context(if args.noise_iod.is_some() { "--noise-iod" } else { "--noise-px" })
}

/// Runs `synth`.
pub fn run(args: SynthArgs) -> anyhow::Result<Outcome> {
    // Everything the user typed is checked before the avatar is read or a file is opened.
    let weights = weights_from(&args)?;
    let noise = noise_from(&args)?;
    if args.format != Format::Jsonl && args.frames != 1 {
        bail!("--format {:?} holds a single frame; use --frames 1 or --format jsonl", args.format);
    }
    let mut outputs = Vec::new();
    if args.out.as_os_str() != "-" {
        outputs.push(("--out", args.out.as_path()));
    }
    outputs.extend(args.plot.as_deref().map(|p| ("--plot", p)));
    distinct::check(&[("--avatar", &args.avatar)], &outputs)?;
    let sequence = Sequence::new(sequence::SequenceSpec {
        frames: args.frames,
        fps: args.fps,
        seed: args.seed,
        weights,
        yaw: args.yaw,
        pitch: args.pitch,
        roll: args.roll,
        ..sequence::SequenceSpec::default()
    })
    .context("synth")?;
    let avatar = yanimoji::avatar::load(&args.avatar)?;
    let generator = Generator::from_avatar(&avatar)?;
    let identity = match args.identity {
        IdentityChoice::Neutral => Identity::NEUTRAL,
        IdentityChoice::Random => Identity::random(args.seed, 0),
    };
    let contour = match args.contour {
        ContourChoice::Anchored => Contour::Anchored,
        ContourChoice::Silhouette => Contour::Silhouette,
        ContourChoice::Outline => Contour::Outline,
    };
    // Frames are streamed to the output as they are made, so a long sequence needs no memory
    // beyond one frame; only the last one is kept, for the plot.
    let mut last = None;
    let mut write_frames = |w: &mut dyn Write| -> std::io::Result<()> {
        for frame in sequence.frames() {
            let params = FaceParams {
                weights: frame.weights,
                pose: frame.pose,
                identity,
                noise,
                contour,
                seed: args.seed,
                sample: frame.index as u64,
                camera: None,
            };
            let sample = face::generate(&generator, &params)
                .map_err(|e| std::io::Error::other(format!("frame {}: {e}", frame.index)))?;
            let text = match args.format {
                Format::Pts => sample.landmarks.to_format(LandmarksFormat::Pts),
                Format::FaceRecognition => sample.landmarks.to_format(LandmarksFormat::FaceRecognition),
                Format::Jsonl => face::record::jsonl_line(frame.index, frame.t_s, &sample),
            };
            w.write_all(text.as_bytes())?;
            last = Some(sample);
        }
        Ok(())
    };
    let staged = if args.out.as_os_str() == "-" {
        let mut stdout = std::io::BufWriter::new(std::io::stdout().lock());
        write_frames(&mut stdout).and_then(|()| stdout.flush()).context("standard output")?;
        None
    } else {
        Some(atomic::stage(&args.out, write_frames)?)
    };
    // Both files are staged before either is renamed into place: all or nothing.
    let plot = match &args.plot {
        Some(plot) => {
            let last = last.as_ref().context("a sequence has at least one frame")?;
            let png = face::plot::png(&last.landmarks, last.camera.width_px, last.camera.height_px, 2.0)?;
            Some(atomic::stage(plot, |w| w.write_all(&png))?)
        }
        None => None,
    };
    staged.into_iter().chain(plot).try_for_each(atomic::Staged::commit)?;
    Ok(Outcome::Ok)
}

impl From<ContourChoice> for Contour {
    fn from(choice: ContourChoice) -> Self {
        match choice {
            ContourChoice::Anchored => Contour::Anchored,
            ContourChoice::Silhouette => Contour::Silhouette,
            ContourChoice::Outline => Contour::Outline,
        }
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Parser)]
    struct Wrapper {
        #[command(flatten)]
        args: SynthArgs,
    }

    fn parse(line: &[&str]) -> SynthArgs {
        Wrapper::try_parse_from(std::iter::once("synth").chain(line.iter().copied())).unwrap().args
    }

    #[test]
    fn bad_input_fails_before_the_avatar_is_read() {
        let missing = ["--avatar", "/nonexistent/avatar.glb"];
        let fails = |extra: &[&str]| {
            let line: Vec<&str> = extra.iter().chain(missing.iter()).copied().collect();
            let err = format!("{:#}", run(parse(&line)).unwrap_err());
            assert!(!err.contains("nonexistent"), "{extra:?} should fail before loading: {err}");
            err
        };
        // Presets are checked by the flag's parser, before `run`.
        let grin = Wrapper::try_parse_from(["synth", "--preset", "grin"]).err().map(|e| e.to_string());
        assert!(grin.is_some_and(|e| e.contains("--preset") && e.contains("unknown preset")));
        assert!(fails(&["--weights", "Jaw=1"]).contains("--weights"));
        assert!(fails(&["--weights", "JawOpen=2"]).contains("outside"));
        assert!(fails(&["--noise-px", "NaN"]).contains("--noise-px"));
        assert!(fails(&["--frames", "0"]).contains("frames"));
        assert!(fails(&["--frames", "5", "--fps", "0"]).contains("fps"));
        assert!(fails(&["--frames", "5", "--fps", "-3"]).contains("fps"));
        assert!(fails(&["--frames", "3", "--format", "pts"]).contains("single frame"));
        assert!(fails(&["--yaw", "inf"]).contains("yaw"));
        assert!(fails(&["--noise-iod", "-0.1"]).contains("--noise-iod"));
    }
}
