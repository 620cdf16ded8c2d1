//! The mapper stage: one frame of 68 landmarks → 51 blendshape weights and a head pose.
//!
//! [`Seed`] is the 2018 YAnimoji algorithm as written (`docs/seed-mapping.md` says what every output
//! is computed from): [`features`] measures a frame (§3.4–§3.8), [`smooth`] filters the measures over
//! time (§3.2), [`calibration`] holds the neutral reference of the first second (§2.3, §3.3),
//! [`rel`] scales changes into [0, 1] (§3.1), [`profile`] holds the parameters θ and bias C (§4),
//! and [`seed`] applies the rules and bindings (§3.5–§3.9). [`input`] reads landmark sequences.
//! [`solve`] is the model-based solver's core (pose and bounded weights by reprojection).

pub mod calibration;
pub mod features;
pub mod fit;
pub(crate) mod fit_frontal;
mod fit_rotation;
mod fit_score;
mod fit_theta;
pub mod frontal;
pub mod input;
mod kind;
mod landmark_sequence;
pub(crate) mod openface;
pub mod profile;
pub mod rel;
pub mod seed;
mod seed_extensions;
pub mod smooth;
pub mod solve;
pub mod weights_input;

pub use calibration::{Calibrated, Calibration, CalibrationError, CalibrationWarning};
pub use kind::MapperKind;
pub use profile::{Profile, ProfileError};
pub use seed::{Seed, SeedError, SeedVariant};
pub use smooth::{OneEuroParams, Smoothing};

use crate::blendshape::Weights;
use crate::landmarks::Landmarks;
use crate::pose::HeadPose;

/// What a mapper recovers from one frame.
/// # Example
/// ```
/// let out = yanimoji::MapperOutput { weights: yanimoji::Weights::NEUTRAL, pose: yanimoji::HeadPose::FRONTAL };
/// assert_eq!(out.weights.nonzero().count(), 0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapperOutput {
    /// The 51 weights, each in [0, 1].
    pub weights: Weights,
    /// Head rotation in degrees (README conventions); no translation.
    pub pose: HeadPose,
}

/// A landmarks → weights mapper that may keep state between frames of one sequence (smoothing,
/// warm starts).
/// # Example
/// Generated landmarks in, weights out, through the solver (the seed mapper works the same way):
/// ```
/// use yanimoji::{Blendshape, FaceParams, Generator, Mapper, Solve, SolveSettings, Weights};
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// let generator = Generator::from_avatar(&avatar)?;
/// let mut solve = Solve::from_avatar(&avatar, generator.camera(), SolveSettings::default())?;
/// let truth = Weights::NEUTRAL.with(Blendshape::JawOpen, 0.7);
/// let sample = generator.generate(&FaceParams { weights: truth, ..FaceParams::default() })?;
/// let out = solve.map(0.0, &sample.landmarks);
/// assert!((out.weights[Blendshape::JawOpen] - 0.7).abs() < 0.05);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait Mapper {
    /// Maps the frame taken at `t_s` seconds. Frames of a sequence come in increasing `t_s`.
    fn map(&mut self, t_s: f64, landmarks: &Landmarks) -> MapperOutput;

    /// Forgets the sequence state, as before a new sequence.
    fn reset(&mut self);
}
