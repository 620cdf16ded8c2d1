//! The flags of `yanimoji map`.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use yanimoji::mapper::{MapperKind, OneEuroParams};

/// Which temporal smoothing to apply to the measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SmoothChoice {
    /// None (always the case for a single frame).
    None,
    /// The seed's weighted moving average (§3.2), see --smooth-weights.
    Average,
    /// A One Euro filter, see --min-cutoff-hz and --beta.
    OneEuro,
}

/// The output's layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OutputFormat {
    /// JSON Lines, one frame a line, seed names: {"frame","t","weights":{name:w},"pose":{"yaw","pitch","roll"}} (degrees).
    Jsonl,
    /// Live Link Face's CSV (Timecode, BlendShapeCount, 52 ARKit curves, head and eye angles in radians).
    LivelinkCsv,
    /// One JSON document: {"frames":[{"frame","t","blendShapes":{arkitName:w},"headRotation":{yaw,pitch,roll}}]} (radians).
    ArkitJson,
}

/// Flags of `yanimoji map`.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// Input: synth JSON Lines, an OpenFace 2.0 FeatureExtraction CSV, a face_recognition JSON /
    /// .pts file (one frame), or a folder of .pts files.
    #[arg(long = "in")]
    pub input: PathBuf,
    /// Output file, in the layout --format says.
    #[arg(long)]
    pub out: PathBuf,
    /// Output layout.
    #[arg(long, value_enum, default_value_t = OutputFormat::Jsonl)]
    pub format: OutputFormat,
    /// livelink-csv: the timecode's frame rate [default: the input's, from its median frame
    /// interval, rounded; 60 for a single frame].
    #[arg(long)]
    pub timecode_fps: Option<u32>,
    /// The mapper (solve calibrates the face shape on the first second and ignores --smooth).
    #[arg(long, value_enum, default_value_t = MapperKind::Seed)]
    pub mapper: MapperKind,
    /// A profile JSON (θ and C); the shipped fitted profile (`Profile::fitted`) otherwise.
    #[arg(long)]
    pub profile: Option<PathBuf>,
    /// Seed mapper: the algorithm exactly as written, without our pose compensation.
    #[arg(long)]
    pub seed_strict: bool,
    /// Temporal smoothing of sequences.
    #[arg(long, value_enum, default_value_t = SmoothChoice::Average)]
    pub smooth: SmoothChoice,
    /// Moving-average weights, newest frame first (normalised to sum to 1).
    #[arg(long, value_delimiter = ',', default_value = "1,1,1")]
    pub smooth_weights: Vec<f32>,
    /// One Euro cutoff at rest, Hz.
    #[arg(long, default_value_t = OneEuroParams::default().min_cutoff_hz)]
    pub min_cutoff_hz: f64,
    /// One Euro speed coefficient.
    #[arg(long, default_value_t = OneEuroParams::default().beta)]
    pub beta: f64,
    /// Use this calibration (from --save-calibration with the same --mapper) instead of the
    /// input's first second. Required for a single frame through the seed mapper.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Solve: points from dlib on renders of this avatar; `shipped` is the profile of dlib on
    /// the bundled avatar (`fit-detector` makes others). Weights landmarks by the detector's
    /// spread and lets the fit take its typical errors as errors, not expressions.
    #[arg(long)]
    pub detector_profile: Option<String>,
    /// Write the calibration made from the lead-in to this file (the solver's: identity, neutral
    /// offsets, camera and avatar fingerprint, versioned JSON).
    #[arg(long)]
    pub save_calibration: Option<PathBuf>,
    /// Solve: the camera's focal length in pixels [default: the input's synth camera, else the
    /// image width].
    #[arg(long)]
    pub focal_px: Option<f32>,
    /// Solve: the image the points are in, WIDTHxHEIGHT [default: the input's `image` (detect) or
    /// `camera` (synth) size, else 640x480].
    #[arg(long)]
    pub image_size: Option<String>,
    /// The avatar whose landmark basis `--mapper solve` fits.
    #[arg(long, default_value = yanimoji::avatar::BUNDLED_PATH)]
    pub avatar: PathBuf,
    /// Frame rate of a .pts folder (timestamps are index / fps).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
}
