//! `yanimoji render`: avatar + weights + pose + camera + lights → PNG or EXR, one frame or a
//! sharded sequence. Glue only: flags become library values, then `render::Renderer` and a writer.

use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context};
use clap::{Args, ValueEnum};
use glam::Vec3;

use super::render_film::{render_with_progress, Writer};
use super::render_input::{
    check_angles, check_directory, check_weights_fit, check_weights_range, output_format, parse_size,
    parse_vec3, read_sequence, resolve_shard, Format,
};
use super::render_preview::{frame_rate, Preview};
use super::render_sequence::{render_sequence, warn_of_missing_targets, SequenceJob};
use super::Outcome;
use yanimoji::avatar::{self, Avatar, MorphWeights};
use yanimoji::camera::Camera;
use yanimoji::face::presets::{Preset, PresetParser};
use yanimoji::face::Generator;
use yanimoji::output::exr::ExrPrecision;
use yanimoji::output::png::{Channels, Tonemap};
use yanimoji::render::{framing, DirectionalLight, Environment, Frame, Integrator, Renderer, Settings};
use yanimoji::HeadPose;

/// Flags of `yanimoji render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The glTF 2.0 avatar (.glb or .gltf). The default, the bundled avatar, is read from the
    /// working directory when it is there, else from the copy the program carries.
    #[arg(long, default_value = yanimoji::avatar::BUNDLED_PATH)]
    pub avatar: PathBuf,
    /// Morph weights `NAME=V,...` (seed or ARKit names), or `INDEX=V` for any model's targets.
    #[arg(long, conflicts_with = "weights_file")]
    pub weights: Option<String>,
    /// Morph weights from a JSON object of names (or target indices) to numbers.
    #[arg(long, conflicts_with = "preset")]
    pub weights_file: Option<PathBuf>,
    /// A named expression.
    #[arg(long, conflicts_with = "weights", value_parser = PresetParser)]
    pub preset: Option<Preset>,
    /// Head yaw in degrees (positive: nose to image-right).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub yaw: f32,
    /// Head pitch in degrees (positive: face tips down).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub pitch: f32,
    /// Head roll in degrees (positive: counter-clockwise in the image).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub roll: f32,
    /// Image size WIDTHxHEIGHT in pixels [default: 512x512, or with --sequence the size of the
    /// lines' camera].
    #[arg(long)]
    pub size: Option<String>,
    /// Samples per pixel (stratified).
    #[arg(long, default_value_t = 16)]
    pub spp: u32,
    /// Light transport.
    #[arg(long, value_enum, default_value_t = Integrator::Direct)]
    pub integrator: Integrator,
    /// Maximum bounces of the path integrator.
    #[arg(long, default_value_t = 8)]
    pub bounces: u32,
    /// Seed of every random number (same seed, same image, on any thread count).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: RAYON_NUM_THREADS, else all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Tile edge in pixels (only affects speed, never the image).
    #[arg(long, default_value_t = 8)]
    pub tile: u32,
    /// Camera position x,y,z (metres, world space); with --camera-target.
    #[arg(long, requires = "camera_target", allow_hyphen_values = true)]
    pub camera_pos: Option<String>,
    /// Point the camera looks at, x,y,z.
    #[arg(long, requires = "camera_pos", allow_hyphen_values = true)]
    pub camera_target: Option<String>,
    /// Vertical field of view in degrees (default 25, or the glTF camera's).
    #[arg(long)]
    pub yfov: Option<f32>,
    /// Use the glTF file's camera with this name or index.
    #[arg(long, conflicts_with = "camera_pos")]
    pub gltf_camera: Option<String>,
    /// Direction towards a single directional light x,y,z: then the scene has exactly that
    /// light and the background, nothing else.
    #[arg(long, allow_hyphen_values = true)]
    pub light_dir: Option<String>,
    /// Irradiance of --light-dir's light in W/m² (a Lambertian ρ facing it shows ρ·E/π).
    #[arg(long, default_value_t = 3.0, requires = "light_dir", allow_negative_numbers = true)]
    pub light_irradiance: f32,
    /// Constant background (and environment) radiance r,g,b, linear; default a gradient sky.
    #[arg(long, allow_hyphen_values = true)]
    pub background: Option<String>,
    /// Background pixels transparent (alpha 0); PNGs get an alpha channel.
    #[arg(long)]
    pub transparent: bool,
    /// PNG view transform: `none` clamps linear values to [0,1]; `filmic` is Narkowicz's ACES
    /// fit x(2.51x+0.03)/(x(2.43x+0.59)+0.14). Both then encode sRGB.
    #[arg(long, value_enum, default_value_t = TonemapArg::None)]
    pub tonemap: TonemapArg,
    /// EXR colour and AOV channels as 32-bit floats instead of half.
    #[arg(long)]
    pub exr_float: bool,
    /// Render one frame per line of a JSON Lines file (`weights` or `truth`, `pose`, and when
    /// present `identity` and `camera`, as `synth` writes them) into --out DIR/ as
    /// frame_00000.png, ...: each frame's face, pose and camera come from its line, so a `synth`
    /// sequence renders the very face its landmarks were taken from. --camera-pos/--gltf-camera
    /// override the lines' cameras; --size rescales them.
    #[arg(long, conflicts_with_all = ["weights", "weights_file", "preset", "yaw", "pitch", "roll"])]
    pub sequence: Option<PathBuf>,
    /// With --sequence: render only frames whose index ≡ K (mod N), given as K/N, or `auto`:
    /// from a Slurm job array (SLURM_ARRAY_TASK_ID and _COUNT, or _MIN/_MAX) or a Kubernetes
    /// Indexed Job (JOB_COMPLETION_INDEX, with --shard-count).
    #[arg(long, requires = "sequence", allow_hyphen_values = true)]
    pub shard: Option<String>,
    /// With --shard auto: the number of shards (a Kubernetes Indexed Job's completions; overrides
    /// Slurm's count).
    #[arg(long, requires = "shard")]
    pub shard_count: Option<usize>,
    /// With --sequence --out DIR: skip frames whose PNG is already there and decodes, and delete
    /// this shard's leftover temporary files, so a killed or pre-empted shard resumes.
    #[arg(long, requires = "sequence", requires = "out", conflicts_with_all = ["animation", "video"])]
    pub skip_existing: bool,
    /// With --sequence: an animated preview of every frame, APNG (.png, .apng) or GIF (.gif).
    #[arg(long, requires = "sequence", conflicts_with = "shard")]
    pub animation: Option<PathBuf>,
    /// With --sequence: a video of every frame (H.264 through `ffmpeg` on PATH), e.g. take.mp4.
    #[arg(long, requires = "sequence", conflicts_with = "shard")]
    pub video: Option<PathBuf>,
    /// Frame rate of --animation and --video [default: from the lines' `t`, else 30].
    #[arg(long)]
    pub animation_fps: Option<f64>,
    /// Output file (.png or .exr), or a directory with --sequence (optional there when
    /// --animation or --video is given).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `--tonemap` values.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum TonemapArg {
    /// Clamp to [0, 1].
    None,
    /// ACES-like filmic curve.
    Filmic,
}

impl From<TonemapArg> for Tonemap {
    fn from(arg: TonemapArg) -> Self {
        match arg {
            TonemapArg::None => Tonemap::None,
            TonemapArg::Filmic => Tonemap::Filmic,
        }
    }
}

fn camera_for(
    args: &RenderArgs,
    avatar: &Avatar,
    neutral: &avatar::PosedMesh,
    size: (u32, u32),
) -> anyhow::Result<Camera> {
    let (w, h) = size;
    if let Some(yfov) = args.yfov {
        ensure!(yfov > 0.0 && yfov < 179.0, "--yfov {yfov}: must be between 0 and 179 degrees");
    }
    if let (Some(pos), Some(target)) = (&args.camera_pos, &args.camera_target) {
        let (eye, target) = (parse_vec3("camera-pos", pos)?, parse_vec3("camera-target", target)?);
        ensure!((target - eye).length() > 1e-9, "--camera-pos and --camera-target coincide");
        let up = if (target - eye).normalize().cross(Vec3::Y).length() < 1e-4 { Vec3::Z } else { Vec3::Y };
        return Ok(Camera::look_at(
            eye,
            target,
            up,
            args.yfov.unwrap_or(framing::DEFAULT_VERTICAL_FOV_DEG),
            w,
            h,
        ));
    }
    if let Some(wanted) = &args.gltf_camera {
        let cameras = avatar.cameras();
        let found = cameras
            .iter()
            .position(|c| &c.name == wanted)
            .or_else(|| wanted.parse::<usize>().ok().filter(|&i| i < cameras.len()));
        let Some(index) = found else {
            let names: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
            bail!("--gltf-camera {wanted:?}: {} has cameras {names:?}", avatar.source().display());
        };
        let c = &cameras[index];
        return Ok(Camera::from_vertical_fov(
            c.world_from_camera,
            args.yfov.unwrap_or(c.vertical_fov_deg),
            w,
            h,
        ));
    }
    framing::avatar_camera(neutral, w, h, args.yfov)
        .with_context(|| format!("{}: the avatar has no vertices", avatar.source().display()))
}

fn settings_for(args: &RenderArgs) -> anyhow::Result<Settings> {
    ensure!(args.spp > 0, "--spp 0: at least one sample per pixel is needed");
    ensure!(args.spp <= 1 << 16, "--spp {}: at most 65536", args.spp);
    ensure!(args.tile > 0, "--tile 0: tiles must be at least one pixel");
    ensure!(args.threads != Some(0), "--threads 0: at least one thread is needed");
    let mut settings = Settings {
        samples_per_pixel: args.spp,
        integrator: args.integrator,
        max_bounces: args.bounces,
        seed: args.seed,
        threads: args.threads,
        tile_px: args.tile,
        transparent: args.transparent,
        ..Settings::default()
    };
    if let Some(bg) = &args.background {
        let c = parse_vec3("background", bg)?;
        ensure!(c.min_element() >= 0.0, "--background {bg:?}: radiance cannot be negative");
        settings.environment = Environment::Constant(c);
    }
    if let Some(dir) = &args.light_dir {
        let d = parse_vec3("light-dir", dir)?;
        ensure!(d.length() > 1e-9, "--light-dir {dir:?}: the direction is zero");
        ensure!(
            args.light_irradiance.is_finite() && args.light_irradiance >= 0.0,
            "--light-irradiance must be >= 0"
        );
        settings.lights = vec![DirectionalLight::new(d, args.light_irradiance)];
        if args.background.is_none() {
            // Exactly that light and the background: the default background is then black.
            settings.environment = Environment::Constant(Vec3::ZERO);
        }
    }
    Ok(settings)
}

/// The one frame's weights, and the flag they came from (for messages).
fn weights_of(args: &RenderArgs) -> anyhow::Result<(MorphWeights, &'static str)> {
    Ok(match (&args.weights, &args.weights_file) {
        (Some(list), _) => (MorphWeights::parse_list(list).context("--weights")?, "--weights"),
        (None, Some(file)) => {
            let at = || format!("--weights-file {}", file.display());
            let text = yanimoji::input::read_text(file, yanimoji::input::Cap::Text).with_context(at)?;
            let value = yanimoji::input::json::parse(&text).with_context(at)?;
            (MorphWeights::from_json_value(&value).with_context(at)?, "--weights-file")
        }
        (None, None) => (args.preset.map(|p| p.weights().into()).unwrap_or_default(), "--preset"),
    })
}

/// Runs `yanimoji render`.
pub fn run(args: RenderArgs) -> anyhow::Result<Outcome> {
    let size_flag = args.size.as_deref().map(|text| parse_size("--size", text)).transpose()?;
    let size = size_flag.unwrap_or((512, 512));
    let settings = settings_for(&args)?;
    let shard = args
        .shard
        .as_deref()
        .map(|text| resolve_shard(text, args.shard_count, &|name| std::env::var(name).ok()))
        .transpose()?;
    let sequence_out = args.sequence.is_some();
    let previews = args.animation.is_some() || args.video.is_some();
    {
        let mut inputs = vec![("--avatar", args.avatar.as_path())];
        inputs.extend(args.weights_file.as_deref().map(|p| ("--weights-file", p)));
        inputs.extend(args.sequence.as_deref().map(|p| ("--sequence", p)));
        let mut outputs = Vec::new();
        if !sequence_out {
            outputs.extend(args.out.as_deref().map(|p| ("--out", p)));
        }
        outputs.extend(args.animation.as_deref().map(|p| ("--animation", p)));
        outputs.extend(args.video.as_deref().map(|p| ("--video", p)));
        yanimoji::output::distinct::check(&inputs, &outputs)?;
    }
    let format = match &args.out {
        Some(out) if sequence_out => {
            check_directory(out, "--out")?;
            Format::Png
        }
        Some(out) => {
            check_directory(out.parent().unwrap_or(Path::new(".")), "--out")?;
            ensure!(!out.is_dir(), "--out {}: is a directory (give a .png or .exr file)", out.display());
            output_format(out)?
        }
        None if sequence_out && previews => Format::Png,
        None if sequence_out => bail!("--sequence needs --out DIR, --animation FILE or --video FILE"),
        None => bail!("--out FILE is required (a .png or .exr)"),
    };
    // Flags the chosen format ignores: said, not silently dropped.
    if format == Format::Exr && matches!(args.tonemap, TonemapArg::Filmic) {
        eprintln!("warning: --tonemap filmic is ignored for .exr output (EXR keeps linear values; the view transform is for PNG)");
    }
    if format == Format::Png && args.exr_float {
        eprintln!("warning: --exr-float is ignored for PNG output (it sets the precision of .exr channels)");
    }
    let (weights, weights_flag) = weights_of(&args)?;
    check_weights_range(&weights, weights_flag)?;
    check_angles(&[("--yaw", args.yaw), ("--pitch", args.pitch), ("--roll", args.roll)])?;
    let frames = args.sequence.as_deref().map(read_sequence).transpose()?;
    let mut preview = match &frames {
        Some(frames) => {
            let times: Vec<Option<f64>> = frames.iter().map(|f| f.t_s).collect();
            let fps = frame_rate(args.animation_fps, &times)?;
            Preview::new(
                args.animation.as_deref(),
                args.video.as_deref(),
                fps,
                Channels::of(&settings),
                args.tonemap.into(),
            )?
        }
        None => Preview::new(None, None, 30.0, Channels::Rgb, Tonemap::None)?,
    };
    let avatar = avatar::load(&args.avatar).context("--avatar")?;
    match &frames {
        Some(frames) => warn_of_missing_targets(&avatar, frames),
        None => check_weights_fit(&avatar, &weights, weights_flag)?,
    }
    let neutral = avatar.morph(&MorphWeights::default());
    let camera = camera_for(&args, &avatar, &neutral, size)?;
    // The face model, for identity warps and the generator's camera; only when a sequence
    // needs them.
    let generator = match &frames {
        Some(frames) if frames.iter().any(|f| !f.identity.is_neutral() || f.camera.is_some()) => {
            Some(Generator::from_avatar(&avatar).with_context(|| {
                format!(
                    "--sequence: its lines carry an identity or camera, which need an avatar with landmark \
                     anchors, and {} has none",
                    avatar.source().display()
                )
            })?)
        }
        _ => None,
    };
    let writer = Writer {
        tonemap: args.tonemap.into(),
        precision: if args.exr_float { ExrPrecision::Float } else { ExrPrecision::Half },
        channels: Channels::of(&settings),
    };
    let mut renderer = Renderer::new(&avatar, camera, settings);
    let Some(frames) = frames else {
        let pose = HeadPose::from_degrees(args.yaw, args.pitch, args.roll);
        let film = render_with_progress(&mut renderer, &Frame::new(&weights).posed(pose), "render")?;
        let out = args.out.as_deref().context("--out is checked above")?;
        writer.write(&film, out, format)?;
        return Ok(Outcome::Ok);
    };
    let job = SequenceJob {
        generator: generator.as_ref(),
        size_flag,
        frame_cameras: args.camera_pos.is_none() && args.gltf_camera.is_none(),
        out: args.out.as_deref(),
        skip_existing: args.skip_existing,
        shard: shard.unwrap_or((0, 1)),
        format,
    };
    render_sequence(&frames, &mut renderer, &writer, &mut preview, &job)?;
    preview.finish()?;
    Ok(Outcome::Ok)
}
