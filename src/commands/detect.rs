//! `yanimoji detect`: PNG/JPEG images → dlib's face detector and 68-point predictor → landmark
//! frames in `synth`'s JSON Lines layout (which `map` reads unchanged), `.pts` or
//! `face_recognition` JSON, and an overlay plot.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context};
use clap::{Args, ValueEnum};
use serde::Serialize;

use super::Outcome;
use yanimoji::detect::{self, BoxSource, FaceBox, Found, LandmarkDetector};
use yanimoji::input::picture::MAX_SIDE_PX;
use yanimoji::input::{read_bytes, Cap};
use yanimoji::landmarks::LandmarksFormat;
use yanimoji::output::{atomic, distinct};

/// Largest image accepted, in pixels (a 64-megapixel RGB image is 192 MB decoded).
const MAX_IMAGE_PIXELS: u64 = 64 << 20;

/// Flags of `yanimoji detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// A PNG or JPEG image, or a folder of them (one frame each, in name order).
    pub input: PathBuf,
    /// Output file (`-` for standard output).
    #[arg(long)]
    pub out: PathBuf,
    /// dlib's shape_predictor_68_face_landmarks.dat [default: $YANIMOJI_DLIB_MODEL, else
    /// /usr/share/dlib/shape_predictor_68_face_landmarks.dat from Debian's libdlib-data].
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Skip face detection: predict in this box, dlib's inclusive pixel rectangle L,T,R,B.
    #[arg(long, allow_hyphen_values = true)]
    pub r#box: Option<String>,
    /// Times the image is doubled before detection (dlib's examples use 1; 0 is faster and
    /// finds only faces larger than about 80 pixels).
    #[arg(long, default_value_t = 1)]
    pub upsample: u32,
    /// Average the predictor over (2K+1)³ boxes around each face's box, shifted and scaled by up
    /// to K steps of 1/90 of its side: on smooth skin dlib's points jump by about a pixel for
    /// changes the eye cannot see, and the mean keeps what the face decides. 0 gives dlib's own
    /// points; 1 (54 predictions, the mirror image's included) is what the shipped detector profile
    /// was fitted on.
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub box_jitter: u32,
    /// Frames per second of a folder (for `t`).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// In a folder, a frame where no face is found is predicted in a box around the previous
    /// frame's points, as trackers do; this turns that off (such frames are then skipped).
    #[arg(long)]
    pub no_track: bool,
    /// Output layout.
    #[arg(long, value_enum, default_value_t = Format::Jsonl)]
    pub format: Format,
    /// Draw the (last) frame's points over its image into this PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// `--format` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// JSON Lines, one frame per line, in `synth`'s layout plus `box`, `score`, `box_source` and
    /// `image`.
    Jsonl,
    /// iBUG `.pts` (one image).
    Pts,
    /// `face_recognition`'s named groups as JSON (one image).
    #[value(name = "face_recognition")]
    FaceRecognition,
}

#[derive(Serialize)]
struct ImageRecord<'a> {
    path: &'a str,
    width: u32,
    height: u32,
}

#[derive(Serialize)]
struct FrameRecord<'a> {
    frame: usize,
    t: f64,
    landmarks: Vec<[f32; 2]>,
    #[serde(rename = "box")]
    face_box: [i64; 4],
    score: Option<f64>,
    box_source: BoxSource,
    image: ImageRecord<'a>,
}

/// The images of `input`: itself, or a folder's PNG and JPEG files in name order.
fn images_of(input: &Path) -> anyhow::Result<Vec<PathBuf>> {
    if !input.is_dir() {
        ensure!(input.exists(), "{}: no such file or folder", input.display());
        return Ok(vec![input.to_path_buf()]);
    }
    let is_image = |p: &Path| {
        p.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(input)
        .with_context(|| input.display().to_string())?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_file() && is_image(p))
        .collect();
    files.sort();
    ensure!(!files.is_empty(), "{}: the folder holds no PNG or JPEG image", input.display());
    Ok(files)
}

/// Decodes one image to RGB, refusing more than [`MAX_IMAGE_PIXELS`] before decoding.
fn read_image(path: &Path) -> anyhow::Result<image::RgbImage> {
    let fail = || format!("{}: cannot read the image", path.display());
    let bytes = read_bytes(path, Cap::Image).with_context(fail)?;
    let image = yanimoji::input::picture::decode(&bytes, MAX_SIDE_PX, MAX_IMAGE_PIXELS)
        .map_err(anyhow::Error::msg)
        .with_context(fail)?;
    Ok(image.to_rgb8())
}

pub(crate) fn parse_box(text: &str) -> anyhow::Result<FaceBox> {
    let values: Vec<i64> = text.split(',').filter_map(|v| v.trim().parse().ok()).collect();
    let [left, top, right, bottom] = values[..] else {
        bail!("--box {text:?}: expected four integers L,T,R,B (dlib's inclusive rectangle)")
    };
    let face = FaceBox { left, top, right, bottom };
    ensure!(right > left && bottom > top, "--box {text:?}: right must exceed left and bottom top");
    ensure!(
        [left, top, right, bottom].iter().all(|v| v.abs() <= 1 << 20),
        "--box {text:?}: coordinates beyond ±{} pixels",
        1 << 20
    );
    Ok(face)
}

/// Runs `yanimoji detect`.
pub fn run(args: DetectArgs) -> anyhow::Result<Outcome> {
    ensure!(args.fps.is_finite() && args.fps > 0.0, "--fps {}: must be a positive number", args.fps);
    ensure!(args.upsample <= 3, "--upsample {}: at most 3 (each doubles the image)", args.upsample);
    let jitter = super::box_jitter(args.box_jitter)?;
    let given = args.r#box.as_deref().map(parse_box).transpose()?;
    let mut inputs = vec![("--in", args.input.as_path())];
    inputs.extend(args.model.as_deref().map(|p| ("--model", p)));
    let mut outputs = Vec::new();
    if args.out.as_os_str() != "-" {
        outputs.push(("--out", args.out.as_path()));
    }
    outputs.extend(args.plot.as_deref().map(|p| ("--plot", p)));
    distinct::check(&inputs, &outputs)?;
    let images = images_of(&args.input)?;
    ensure!(
        images.len() == 1 || args.format == Format::Jsonl,
        "--format {:?}: writes one image's points, and {} holds {} images (use jsonl)",
        args.format,
        args.input.display(),
        images.len()
    );
    let model = detect::locate_model(args.model.as_deref())?;
    let detector =
        LandmarkDetector::new(detect::load_predictor(&model)?, args.upsample).with_box_jitter(jitter);
    let single = images.len() == 1 && !args.input.is_dir();

    let mut text = String::new();
    let mut last: Option<(Found, image::RgbImage)> = None;
    let (mut tracked, mut skipped) = (0usize, 0usize);
    for (index, path) in images.iter().enumerate() {
        let image = read_image(path)?;
        let result = match given {
            Some(face) => Some(Found {
                landmarks: detector.landmarks_in(&image, face),
                face,
                score: None,
                source: BoxSource::Given,
            }),
            None => detector.detect(&image),
        };
        let result = match (result, &last) {
            (Some(r), _) => r,
            (None, _) if single => bail!("{}: no face found (try --upsample 2, or --box)", path.display()),
            (None, Some((previous, _))) if !args.no_track => {
                tracked += 1;
                let face = detect::box_around(&previous.landmarks);
                let landmarks = detector.landmarks_in(&image, face);
                Found { landmarks, face, score: None, source: BoxSource::Tracked }
            }
            (None, _) => {
                skipped += 1;
                eprintln!("warning: {}: no face found; the frame is skipped", path.display());
                continue;
            }
        };
        text += &match args.format {
            Format::Jsonl => record_line(index, index as f64 / args.fps, &result, path, &image),
            Format::Pts => result.landmarks.to_format(LandmarksFormat::Pts),
            Format::FaceRecognition => result.landmarks.to_format(LandmarksFormat::FaceRecognition),
        };
        last = Some((result, image));
    }
    if tracked + skipped > 0 {
        eprintln!(
            "detect: no face found in {} of {} frames: {tracked} predicted in a box around the previous \
             frame's points, {skipped} skipped",
            tracked + skipped,
            images.len()
        );
    }
    let Some((last, last_image)) = last else {
        bail!("{}: no face found in any of its {} images", args.input.display(), images.len())
    };
    let plot = args
        .plot
        .as_ref()
        .map(|_| yanimoji::face::plot::over_image(&last.landmarks, &last_image))
        .transpose()?;
    let mut files: Vec<(&Path, &[u8])> = Vec::new();
    if let (Some(path), Some(png)) = (&args.plot, &plot) {
        files.push((path, png));
    }
    if args.out.as_os_str() == "-" {
        atomic::write_all(&files)?;
        std::io::stdout().lock().write_all(text.as_bytes()).context("standard output")?;
    } else {
        files.push((&args.out, text.as_bytes()));
        atomic::write_all(&files)?;
    }
    Ok(Outcome::Ok)
}

/// One JSON line: `synth`'s fields (`frame`, `t`, `landmarks`) and the detection's.
fn record_line(frame: usize, t: f64, found: &Found, path: &Path, image: &image::RgbImage) -> String {
    let b = found.face;
    let record = FrameRecord {
        frame,
        t,
        landmarks: found.landmarks.points().iter().map(|p| [p.x, p.y]).collect(),
        face_box: [b.left, b.top, b.right, b.bottom],
        score: found.score,
        box_source: found.source,
        image: ImageRecord { path: &path.to_string_lossy(), width: image.width(), height: image.height() },
    };
    let mut line = serde_json::to_string(&record).expect("frame records always serialise");
    line.push('\n');
    line
}
