//! `yanimoji roundtrip --sequence seq.jsonl --animation rt.png|.gif`: a `synth` sequence mapped as
//! `map` would (calibrated on its first second), then animated frame by frame: truth render,
//! landmarks over it, and the render of what the mapper recovered, with each frame's errors.

use std::path::Path;

use anyhow::{bail, Context};

use yanimoji::avatar;
use yanimoji::face::Generator;
use yanimoji::mapper::input::{self, LeadIn};
use yanimoji::mapper::{weights_input, OneEuroParams, Profile};
use yanimoji::output::animation::{encode_apng, encode_gif, Frames};
use yanimoji::output::png::Channels;
use yanimoji::output::{atomic, distinct};
use yanimoji::render::Settings;
use yanimoji::sheet::{RoundtripAnimator, RoundtripFrame};

use super::map_args::{MapArgs, OutputFormat, SmoothChoice};
use super::map_build::BuiltMapper;
use super::roundtrip::{LandmarkChoice, RoundtripArgs};
use super::Outcome;

/// Largest panel edge, pixels.
const MAX_SIZE_PX: u32 = 1024;

/// Runs `roundtrip --sequence`: `sequence` and `animation` are the flags' paths.
pub fn run(args: &RoundtripArgs, sequence: &Path, animation: &Path) -> anyhow::Result<Outcome> {
    check_flags(args)?;
    let gif = match animation.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("png" | "apng") => false,
        Some("gif") => true,
        _ => bail!("--animation {}: the extension must be .png, .apng or .gif", animation.display()),
    };
    let mut inputs = vec![("--sequence", sequence), ("--avatar", args.avatar.as_path())];
    inputs.extend(args.profile.as_deref().map(|p| ("--profile", p)));
    distinct::check_text(&inputs, &[("--animation", animation)], &[])?;

    // The truth of every line (file:line for a line without it), then its landmarks.
    let truths = weights_input::read(sequence)?;
    let mut truth = Vec::with_capacity(truths.len());
    for line in &truths {
        let Some(weights) = line.weights else {
            bail!(
                "{}:{}: no `truth` (roundtrip needs synth's lines, with their truth)",
                sequence.display(),
                line.line
            );
        };
        truth.push(weights);
    }
    let landmarks = input::read(sequence, 30.0)?;
    if let Some(bad) = landmarks.bad.first() {
        bail!("{bad}");
    }
    let landmarks = landmarks.accept(LeadIn::Calibrates)?;
    if landmarks.frames.len() != truths.len() {
        bail!(
            "{}: {} lines with landmarks but {} lines in all: every line must be a frame",
            sequence.display(),
            landmarks.frames.len(),
            truths.len()
        );
    }

    let avatar = avatar::load(&args.avatar)?;
    let generator = Generator::from_avatar(&avatar)
        .with_context(|| format!("{}: no landmark anchors, so no face to warp", args.avatar.display()))?;
    let profile = match &args.profile {
        Some(path) => Profile::load(path)?,
        None => Profile::fitted(),
    };
    let mut mapper = BuiltMapper::new(&map_args(args, sequence, animation), &profile, &landmarks)?;
    let settings = Settings { samples_per_pixel: args.spp, seed: args.seed, ..Settings::default() };
    let mut animator = RoundtripAnimator::new(&avatar, &generator, args.size, settings);
    let times: Vec<Option<f64>> = truths.iter().map(|l| l.t_s).collect();
    let fps = super::render_preview::frame_rate(None, &times)?;
    let mut frames: Option<Frames> = None;
    let (mut mae_sum, mut pose_sum) = (0.0_f64, 0.0_f64);
    for (index, (frame, line)) in landmarks.frames.iter().zip(&truths).enumerate() {
        let out = mapper.as_mapper().map(frame.t_s, &frame.landmarks);
        let camera = match &line.camera {
            Some(record) => record
                .to_camera(generator.camera().world_from_camera)
                .map_err(|problem| anyhow::anyhow!("{}:{}: {problem}", sequence.display(), line.line))?,
            None => *generator.camera(),
        };
        let shown = RoundtripFrame {
            index,
            t_s: frame.t_s,
            truth: &truth[index],
            truth_pose: line.pose,
            identity: &line.identity,
            recovered: &out.weights,
            recovered_pose: out.pose,
            landmarks: frame.landmarks.points(),
            camera,
            source: "anchors",
        };
        let (mae, pose) = yanimoji::sheet::roundtrip_animation::frame_errors(
            &truth[index],
            line.pose,
            &out.weights,
            out.pose,
        );
        mae_sum += f64::from(mae);
        pose_sum += f64::from(pose);
        let picture = animator.frame(&shown).with_context(|| format!("rendering frame {index}"))?;
        let frames = frames.get_or_insert_with(|| {
            Frames::new(picture.width(), picture.height(), (1000.0 / fps).round() as u32)
        });
        // The sheet is opaque, so its premultiplied pixels are its straight ones.
        frames.rgba.push(picture.data().to_vec());
    }
    let frames = frames.with_context(|| format!("{}: no frames", sequence.display()))?;
    let bytes = if gif { encode_gif(&frames) } else { encode_apng(&frames, Channels::Rgb) }
        .map_err(|problem| anyhow::anyhow!("--animation {}: {problem}", animation.display()))?;
    atomic::write(animation, &bytes)?;
    let n = frames.rgba.len() as f64;
    eprintln!(
        "roundtrip: {} frames through {} (mean weight MAE {:.4}, mean pose error {:.2} deg) -> {}",
        frames.rgba.len(),
        args.mapper.name(),
        mae_sum / n,
        pose_sum / n,
        animation.display()
    );
    Ok(Outcome::Ok)
}

/// Flags that mean nothing for a sequence.
fn check_flags(args: &RoundtripArgs) -> anyhow::Result<()> {
    if args.landmarks == LandmarkChoice::Detector || args.detections.is_some() {
        bail!(
            "--landmarks detector with --sequence is not supported yet: the animation maps the \
             sequence's own landmarks (its anchors)"
        );
    }
    for (flag, set) in [
        ("--json", args.json.is_some()),
        ("--csv", args.csv.is_some()),
        ("--plot", args.plot.is_some()),
        ("--save-detections", args.save_detections.is_some()),
        ("--detector-profile", args.detector_profile.is_some()),
        ("--ridge-px2", args.ridge_px2.is_some()),
        ("--lasso-px2", args.lasso_px2.is_some()),
    ] {
        if set {
            bail!("{flag} is for generated samples, not --sequence");
        }
    }
    if !(1..=MAX_SIZE_PX).contains(&args.size) {
        bail!("--size {}: must be 1 to {MAX_SIZE_PX} pixels", args.size);
    }
    if !(1..=1 << 16).contains(&args.spp) {
        bail!("--spp {}: must be 1 to 65536", args.spp);
    }
    Ok(())
}

/// The flags `map` would run this mapper with on `sequence`.
fn map_args(args: &RoundtripArgs, sequence: &Path, animation: &Path) -> MapArgs {
    MapArgs {
        input: sequence.to_path_buf(),
        out: animation.to_path_buf(),
        format: OutputFormat::Jsonl,
        timecode_fps: None,
        mapper: args.mapper,
        profile: args.profile.clone(),
        seed_strict: args.seed_strict,
        smooth: SmoothChoice::Average,
        smooth_weights: vec![1.0, 1.0, 1.0],
        min_cutoff_hz: OneEuroParams::default().min_cutoff_hz,
        beta: OneEuroParams::default().beta,
        calibration: None,
        detector_profile: None,
        save_calibration: None,
        focal_px: None,
        image_size: None,
        avatar: args.avatar.clone(),
        fps: 30.0,
    }
}
