//! What a round trip samples: its spec, each sample's parameters, each identity group's face and
//! neutral lead-in, and why a run can fail. The anchor run, the detector run and the fit sets all
//! draw from here, so they see the same faces.

use crate::camera::Camera;
use crate::face::rng;
use crate::face::{Contour, FaceParams, Generator, Identity, Noise, RandomExpression};
use crate::landmarks::Landmarks;
use crate::pose::HeadPose;

/// What to generate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoundTripSpec {
    /// Number of samples (calibration frames not counted).
    pub count: usize,
    /// Seed of everything random.
    pub seed: u64,
    /// Landmark noise.
    pub noise: Noise,
    /// Yaw drawn uniformly in ±this, degrees.
    pub max_yaw_deg: f32,
    /// Pitch drawn uniformly in ±this, degrees.
    pub max_pitch_deg: f32,
    /// Roll drawn uniformly in ±this, degrees.
    pub max_roll_deg: f32,
    /// Random identities (one per `samples_per_identity`) or the avatar as built.
    pub random_identity: bool,
    /// Samples sharing one identity and its calibration.
    pub samples_per_identity: usize,
    /// Jaw contour of the generated landmarks.
    pub contour: Contour,
    /// Frame rate of the lead-in; it lasts one second.
    pub fps: f64,
    /// The camera every lead-in and sample is seen through (and the solver told of); `None` is
    /// the generator's.
    pub camera: Option<Camera>,
}

impl Default for RoundTripSpec {
    fn default() -> Self {
        Self {
            count: 1000,
            seed: 1,
            noise: Noise::None,
            max_yaw_deg: 30.0,
            max_pitch_deg: 30.0,
            max_roll_deg: 10.0,
            random_identity: true,
            samples_per_identity: 20,
            contour: Contour::Anchored,
            fps: 30.0,
            camera: None,
        }
    }
}

/// Why a round trip could not run.
#[derive(Debug, thiserror::Error)]
pub enum RoundTripError {
    /// A generated point fell off the camera.
    #[error("sample {sample}: landmark {point} is off the camera")]
    OffCamera {
        /// Sample index.
        sample: usize,
        /// Landmark index.
        point: usize,
    },
    /// The seed mapper could not be calibrated or built.
    #[error("seed mapper: {0}")]
    Seed(String),
    /// The solver could not be built (a detector profile for another avatar).
    #[error("solve: {0}")]
    Solve(String),
    /// Saved detections that are not this run's pictures.
    #[error("saved detections: {0}")]
    Saved(String),
}

const POSE_STREAM: u64 = 16;

/// Sample `index` of `spec`: its random sparse expression, pose (uniform within the bounds) and
/// noise, for `identity`.
#[must_use]
pub fn sample_params(spec: &RoundTripSpec, identity: Identity, index: usize) -> FaceParams {
    let u = |k: u64| rng::unit(spec.seed, POSE_STREAM, index as u64 * 4 + k) as f32 * 2.0 - 1.0;
    FaceParams {
        weights: RandomExpression::default().draw(spec.seed, index as u64),
        pose: HeadPose::from_degrees(
            u(0) * spec.max_yaw_deg,
            u(1) * spec.max_pitch_deg,
            u(2) * spec.max_roll_deg,
        ),
        identity,
        noise: spec.noise,
        contour: spec.contour,
        seed: spec.seed,
        sample: (1 << 40) + index as u64,
        camera: spec.camera,
    }
}

/// The identity of sample group `group` (one per `samples_per_identity` samples).
#[must_use]
pub fn group_identity(spec: &RoundTripSpec, group: usize) -> Identity {
    if spec.random_identity {
        Identity::random(spec.seed, group as u64)
    } else {
        Identity::NEUTRAL
    }
}

/// Frames in the one-second lead-in at `spec.fps`.
#[must_use]
pub fn lead_in_frames(spec: &RoundTripSpec) -> usize {
    spec.fps.round().max(2.0) as usize
}

/// The one-second neutral, frontal calibration lead-in of sample group `group` (seed §2.3):
/// `(t_s, landmarks)` per frame, with the spec's noise and contour.
///
/// # Errors
/// A lead-in point off the camera (reported as the group's first sample).
pub fn lead_in(
    generator: &Generator,
    spec: &RoundTripSpec,
    group: usize,
    identity: Identity,
) -> Result<Vec<(f64, Landmarks)>, RoundTripError> {
    let per = spec.samples_per_identity.max(1);
    (0..lead_in_frames(spec))
        .map(|k| {
            let params = FaceParams {
                identity,
                noise: spec.noise,
                contour: spec.contour,
                seed: spec.seed,
                sample: ((group as u64) << 20) + k as u64,
                camera: spec.camera,
                ..FaceParams::default()
            };
            let sample = generator
                .generate(&params)
                .map_err(|_| RoundTripError::OffCamera { sample: group * per, point: 0 })?;
            Ok((k as f64 / spec.fps, sample.landmarks))
        })
        .collect()
}
