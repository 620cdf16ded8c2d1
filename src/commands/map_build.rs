//! The mapper `yanimoji map` runs, built from its flags: the seed with its calibration (from
//! `--calibration` or the input's lead-in) and smoothing, or the solver through the input's camera,
//! calibrated the same two ways.

use std::path::Path;
use std::sync::Arc;

use anyhow::{ensure, Context};
use glam::{Affine3A, Mat3, Vec3};

use yanimoji::camera::Camera;
use yanimoji::landmark_model::LandmarkModel;
use yanimoji::mapper::input::{InputKind, Sequence};
use yanimoji::mapper::solve::{image_camera, DetectorProfile, Solve, SolveSettings};
use yanimoji::mapper::{
    Calibration, CalibrationWarning, Mapper, MapperKind, OneEuroParams, Profile, Seed, Smoothing,
};

use super::map_args::{MapArgs, SmoothChoice};
use super::render_input::parse_size;

/// The mapper of one run, with what it was calibrated on.
pub(super) enum BuiltMapper {
    /// The seed and the calibration it measures against.
    Seed(Box<Seed>, Box<Calibration>),
    /// The solver (its calibration inside).
    Solve(Box<Solve>),
}

impl BuiltMapper {
    /// Builds what `--mapper` asks for on `sequence`.
    pub(super) fn new(args: &MapArgs, profile: &Profile, sequence: &Sequence) -> anyhow::Result<Self> {
        Ok(match args.mapper {
            MapperKind::Seed => {
                let calibration = seed_calibration(args, sequence)?;
                let built = Seed::new(profile, &calibration, &smoothing(args, sequence.frames.len()))?;
                if !args.seed_strict && !built.compensates_pose() {
                    eprintln!(
                        "warning: the calibration has no neutral points (written before they were saved), so \
                         the seed runs without pose compensation, as with --seed-strict"
                    );
                }
                let seed = if args.seed_strict { built.strict() } else { built };
                BuiltMapper::Seed(Box::new(seed), Box::new(calibration))
            }
            MapperKind::Solve => BuiltMapper::Solve(Box::new(calibrated_solver(args, sequence)?)),
        })
    }

    /// The mapper to run frames through.
    pub(super) fn as_mapper(&mut self) -> &mut dyn Mapper {
        match self {
            BuiltMapper::Seed(seed, _) => seed.as_mut(),
            BuiltMapper::Solve(solve) => solve.as_mut(),
        }
    }

    /// What `--save-calibration` writes; `None` when nothing was calibrated (a single frame).
    pub(super) fn calibration_json(&self) -> Option<String> {
        match self {
            BuiltMapper::Seed(_, calibration) => Some(calibration.to_json_string()),
            BuiltMapper::Solve(solve) => solve.calibration_json(),
        }
    }

    /// The summary line's "calibration: …".
    pub(super) fn calibrated_on(&self, from_file: Option<&Path>) -> String {
        match (self, from_file) {
            (BuiltMapper::Solve(_), Some(path)) => format!("from {}", path.display()),
            (BuiltMapper::Solve(solve), None) => solve
                .calibration()
                .map_or_else(|| "none: the avatar as built".to_string(), |c| format!("{} frames", c.frames)),
            (BuiltMapper::Seed(_, c), _) => format!("{} frames at {:.2} fps", c.frames, c.fps),
        }
    }
}

/// The seed's calibration: `--calibration`, else the input's lead-in (a single frame has none).
fn seed_calibration(args: &MapArgs, sequence: &Sequence) -> anyhow::Result<Calibration> {
    if let Some(path) = &args.calibration {
        return Ok(Calibration::load(path)?);
    }
    if sequence.kind == InputKind::SingleFrame {
        anyhow::bail!(
            "{}: a single frame has no neutral lead-in to calibrate on; pass --calibration FILE \
             (write one with --save-calibration from a sequence of the same face)",
            args.input.display()
        );
    }
    let calibrated = Calibration::from_lead_in(sequence.frames.iter().map(|f| (f.t_s, &f.landmarks)))
        .with_context(|| format!("{}: calibration", args.input.display()))?;
    for warning in &calibrated.warnings {
        eprintln!("warning: {}: {warning}", args.input.display());
    }
    Ok(calibrated.calibration)
}

/// The seed's temporal smoothing (none for a single frame).
fn smoothing(args: &MapArgs, frames: usize) -> Smoothing {
    match (args.smooth, frames) {
        (SmoothChoice::None, _) | (_, 1) => Smoothing::None,
        (SmoothChoice::Average, _) => Smoothing::Average { weights: args.smooth_weights.clone() },
        (SmoothChoice::OneEuro, _) => Smoothing::OneEuro(OneEuroParams {
            min_cutoff_hz: args.min_cutoff_hz,
            beta: args.beta,
            ..OneEuroParams::default()
        }),
    }
}

/// The solver for `--avatar` through the input's camera, calibrated from `--calibration` or on
/// the input's first second (warning when that lead-in does not look neutral).
fn calibrated_solver(args: &MapArgs, sequence: &Sequence) -> anyhow::Result<Solve> {
    let avatar = yanimoji::avatar::load(&args.avatar)?;
    let model = LandmarkModel::from_avatar(&avatar)?;
    let camera = solve_camera(args, sequence)?;
    let mut solve = match args.detector_profile.as_deref() {
        None => Solve::new(model, &camera, SolveSettings::default()),
        Some(choice) => {
            let profile = match choice {
                "shipped" => DetectorProfile::shipped(),
                path => DetectorProfile::load(Path::new(path))?,
            };
            Solve::with_detector_profile(model, &camera, SolveSettings::detected(), Arc::new(profile))
                .map_err(|e| anyhow::anyhow!("--detector-profile {choice}: {e}"))?
        }
    };
    if let Some(path) = &args.calibration {
        solve.load_calibration(path)?;
    } else if sequence.kind != InputKind::SingleFrame {
        let t0 = sequence.frames.first().map_or(0.0, |f| f.t_s);
        let lead_in: Vec<_> = sequence
            .frames
            .iter()
            .take_while(|f| f.t_s < t0 + yanimoji::mapper::calibration::WINDOW_S)
            .map(|f| f.landmarks)
            .collect();
        let fit = solve.calibrate(&lead_in);
        eprintln!(
            "solve calibration: {} frames, residual {:.2} px rms before the neutral offsets, identity {:?}",
            lead_in.len(),
            fit.rms_residual_px,
            fit.identity.to_array()
        );
        if let Some((shape, weight)) = fit.not_neutral() {
            let warning = CalibrationWarning::NotNeutral { shape, weight: weight as f32 };
            eprintln!("warning: {}: {warning}", args.input.display());
        }
        if solve.settings().lead_in_faces_camera {
            let turn = solve.estimated_lead_in_pose(&lead_in);
            if yanimoji::mapper::calibration::beyond_frontal(turn.yaw, turn.pitch) {
                let warning =
                    CalibrationWarning::TurnedReference { yaw_deg: turn.yaw, pitch_deg: turn.pitch };
                eprintln!("warning: {}: {warning}", args.input.display());
            }
        }
    }
    Ok(solve)
}

/// The camera the points were seen through: `--image-size` and `--focal-px`, checked against what
/// the input's lines say (`detect`'s image size, `synth`'s whole camera), the principal point at
/// the image centre unless a synth camera says otherwise. Without either, 640x480.
fn solve_camera(args: &MapArgs, sequence: &Sequence) -> anyhow::Result<Camera> {
    let size = args.image_size.as_deref().map(|text| parse_size("--image-size", text)).transpose()?;
    if let Some(focal) = args.focal_px {
        ensure!(focal.is_finite() && focal > 0.0, "--focal-px {focal}: must be a positive number of pixels");
    }
    let input = args.input.display();
    let Some(image) = sequence.image else {
        let (width, height) = size.unwrap_or_else(|| {
            eprintln!("note: {input} does not give its image size; assuming 640x480 (give --image-size WxH)");
            (640, 480)
        });
        return Ok(image_camera(width, height, args.focal_px));
    };
    if let Some((width, height)) = size {
        ensure!(
            (width, height) == (image.width_px, image.height_px),
            "{input}: --image-size {width}x{height}, but the input's frames are {}x{}",
            image.width_px,
            image.height_px
        );
    }
    let Some((focal, principal)) = image.intrinsics else {
        return Ok(image_camera(image.width_px, image.height_px, args.focal_px));
    };
    if let Some(flag) = args.focal_px {
        ensure!(
            (flag - focal).abs() <= 1e-4 * focal,
            "{input}: --focal-px {flag}, but the input's camera has a {focal} px focal length"
        );
    }
    let pose = match image.world_from_camera {
        None => Affine3A::IDENTITY,
        Some(rows) => {
            let column = |j: usize| Vec3::new(rows[0][j], rows[1][j], rows[2][j]);
            let rotation = Mat3::from_cols(column(0), column(1), column(2));
            let off = (rotation.transpose() * rotation - Mat3::IDENTITY).to_cols_array();
            ensure!(
                off.iter().all(|v| v.abs() < 1e-3),
                "{input}: the camera's world_from_camera is not a rotation and a translation"
            );
            Affine3A::from_mat3_translation(rotation, column(3))
        }
    };
    Ok(Camera::from_intrinsics(focal, principal.into(), image.width_px, image.height_px, pose))
}
