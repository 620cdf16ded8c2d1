//! The seed fit's training set (seed §4): generated noise-free samples with ground truth over the
//! seed's head-rotation range, each identity calibrated on its own one-second neutral, frontal
//! lead-in exactly as the round trip does, and the fit run on them (the library side of `yanimoji fit`).

use rayon::prelude::*;

use super::sampling::{group_identity, lead_in, RoundTripError, RoundTripSpec};
use crate::blendshape::{Blendshape, Weights};
use crate::face::rng;
use crate::face::{FaceParams, Generator, RandomExpression};
use glam::Vec2;

use crate::landmarks::{Landmarks, COUNT};
use crate::mapper::features::measure;
use crate::mapper::features::Features;
use crate::mapper::fit::{self, FitError, FitSample, FitSettings, Fitted, PoseSample, GAMMA};
use crate::mapper::fit_frontal::{fit_frontal, DepthGroup};
use crate::mapper::profile::ALL_RULES;
use crate::mapper::seed::RuleInputs;
use crate::mapper::{Calibration, Profile, Seed, SeedVariant, Smoothing};
use crate::pose::HeadPose;

/// What to fit on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitSpec {
    /// Number of samples (calibration frames not counted).
    pub samples: usize,
    /// Seed of everything random.
    pub seed: u64,
    /// Samples sharing one random identity and its calibration.
    pub samples_per_identity: usize,
    /// Yaw drawn uniformly in ±this, degrees.
    pub max_yaw_deg: f32,
    /// Pitch drawn uniformly in ±this, degrees.
    pub max_pitch_deg: f32,
    /// Roll drawn uniformly in ±this, degrees.
    pub max_roll_deg: f32,
    /// Share of the samples that are frontal (whole sweep / random / control triples, drawn);
    /// the rest are posed within the bounds.
    pub frontal_share: f64,
    /// Fit the pose-compensated seed, or the seed exactly as written.
    pub variant: SeedVariant,
}

impl Default for FitSpec {
    fn default() -> Self {
        // 3000 samples: 125 identities, ≈ 34 sweep samples per rule output; the release fit takes
        // a few seconds on 2 cores, so the shipped-profile test can re-fit it. Seed 2018 (the seed's
        // year), not the round trip's default 1, so the identities the fit sees are not the ones
        // `roundtrip` measures. Poses over the seed's whole range (§3.5: ±30°), roll as the round trip;
        // half of them frontal: posed samples alone set the dead zones by the pose compensation's
        // residue at extreme poses, and frontal faces then read too little (tuned on round-trip
        // seed 5: shares 0, ¼, ⅓, ½ gave S+M mae_active 0.187, 0.171, 0.170, 0.158 frontally and
        // 0.216, 0.204, 0.201, 0.196 at ±25°, skill at ±25° 0.425, 0.424, 0.429, 0.422).
        Self {
            samples: 3000,
            seed: 2018,
            samples_per_identity: 24,
            max_yaw_deg: 30.0,
            max_pitch_deg: 30.0,
            max_roll_deg: 10.0,
            frontal_share: 0.5,
            variant: SeedVariant::PoseCompensated,
        }
    }
}

impl FitSpec {
    /// Whether the samples turn the head (so the rotation gains can be fitted).
    #[must_use]
    pub fn posed(&self) -> bool {
        self.frontal_share < 1.0 && (self.max_yaw_deg > 0.0 || self.max_pitch_deg > 0.0)
    }
}

/// Why the fit set or the fit failed.
#[derive(Debug, thiserror::Error)]
pub enum FitSetError {
    /// Generating or calibrating failed.
    #[error(transparent)]
    Generate(#[from] RoundTripError),
    /// The fit failed.
    #[error(transparent)]
    Fit(#[from] FitError),
}

/// One generated fit frame with its truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitFrame {
    /// What the mapper sees.
    pub landmarks: Landmarks,
    /// The weights that made it (y').
    pub truth: Weights,
    /// The head pose that made it.
    pub pose: HeadPose,
    /// Part of the zero-control set (eq. 31).
    pub control: bool,
}

/// The generated fit set: per identity, its lead-in calibration and its frames, in sample order.
#[derive(Clone, Debug)]
pub struct FitFrames {
    /// `(calibration, frames)` per identity.
    pub groups: Vec<(Calibration, Vec<FitFrame>)>,
}

const LEVEL_STREAM: u64 = 24;
const POSE_STREAM: u64 = 25;
const FRONTAL_STREAM: u64 = 26;
const RANDOM_OFFSET: u64 = 1 << 32;
const CONTROL_OFFSET: u64 = 2 << 32;

/// The truth of sample `index`. Three kinds in turn: (0) one rule output (round robin, seed order)
/// at a random level in (0, 1] alone, with its §3.9 binding partners made consistent (BrowsU_C =
/// 0.4·BrowsU_L, LipsPucker = LipsFunnel/2, EyeOpen = EyeUp); (1) a random sparse expression
/// drawn like the round trip's (1–4 shapes, weights 0.2–1); (2) a zero-control sample (eq. 31):
/// 1–4 shapes with weights below γ/2.
#[must_use]
pub fn sample_truth(seed: u64, index: usize) -> (Weights, bool) {
    use Blendshape as B;
    let i = index as u64;
    match index % 3 {
        0 => {
            let shape = ALL_RULES[(index / 3) % ALL_RULES.len()];
            let level = 1.0 - rng::unit(seed, LEVEL_STREAM, i) as f32;
            let mut w = Weights::NEUTRAL.with(shape, level);
            match shape {
                B::BrowsUL | B::BrowsUR => w[B::BrowsUC] = 0.8 * level / 2.0,
                B::LipsFunnel => w[B::LipsPucker] = level / 2.0,
                B::EyeUpL => w[B::EyeOpenL] = level,
                B::EyeUpR => w[B::EyeOpenR] = level,
                _ => {}
            }
            (w, false)
        }
        1 => (RandomExpression::default().draw(seed, RANDOM_OFFSET + i), false),
        _ => {
            // Below γ/2, so an output that tracks its truth exactly keeps a margin under γ.
            let small = RandomExpression { max_active: 4, min_weight: 0.0, max_weight: GAMMA / 2.0 };
            (small.draw(seed, CONTROL_OFFSET + i), true)
        }
    }
}

fn sample_pose(spec: &FitSpec, index: usize) -> HeadPose {
    // Whole sweep / random / control triples are frontal, each with probability `frontal_share`.
    if rng::unit(spec.seed, FRONTAL_STREAM, (index / 3) as u64) < spec.frontal_share {
        return HeadPose::default();
    }
    let u = |k: u64| rng::unit(spec.seed, POSE_STREAM, index as u64 * 4 + k) as f32 * 2.0 - 1.0;
    HeadPose::from_degrees(u(0) * spec.max_yaw_deg, u(1) * spec.max_pitch_deg, u(2) * spec.max_roll_deg)
}

/// Generates the fit frames: noise-free, anchored contour, poses within the spec's bounds, a new
/// random identity every `samples_per_identity` samples with its own (frontal) round-trip lead-in
/// calibration.
///
/// # Errors
/// A point off the camera, or a calibration failure.
pub fn fit_frames(generator: &Generator, spec: &FitSpec) -> Result<FitFrames, RoundTripError> {
    let per = spec.samples_per_identity.max(1);
    let round_trip = RoundTripSpec {
        count: spec.samples,
        seed: spec.seed,
        samples_per_identity: per,
        ..RoundTripSpec::default()
    };
    let groups: Vec<usize> = (0..spec.samples.div_ceil(per)).collect();
    let groups: Result<Vec<(Calibration, Vec<FitFrame>)>, RoundTripError> = groups
        .par_iter()
        .map(|&g| {
            let identity = group_identity(&round_trip, g);
            let lead_in = lead_in(generator, &round_trip, g, identity)?;
            let calibration = Calibration::from_lead_in(lead_in.iter().map(|(t, l)| (*t, l)))
                .map_err(|e| RoundTripError::Seed(e.to_string()))?
                .calibration;
            let frames = (g * per..((g + 1) * per).min(spec.samples))
                .map(|i| {
                    let (truth, control) = sample_truth(spec.seed, i);
                    let pose = sample_pose(spec, i);
                    let params = FaceParams {
                        weights: truth,
                        pose,
                        identity,
                        seed: spec.seed,
                        sample: (1 << 40) + i as u64,
                        ..FaceParams::default()
                    };
                    let sample = generator.generate(&params).map_err(|e| RoundTripError::OffCamera {
                        sample: i,
                        point: match e {
                            crate::face::GenerateError::OffCamera(p) => p,
                        },
                    })?;
                    Ok(FitFrame { landmarks: sample.landmarks, truth, pose, control })
                })
                .collect::<Result<Vec<_>, RoundTripError>>()?;
            Ok((calibration, frames))
        })
        .collect();
    Ok(FitFrames { groups: groups? })
}

/// Each frame's rule inputs as a seed mapper with `profile`'s rotation gains measures them
/// (pose compensation, unless `variant` is strict, depends on the gains; θ and C do not enter).
///
/// # Errors
/// The profile is unusable.
pub fn fit_samples(
    frames: &FitFrames,
    profile: &Profile,
    variant: SeedVariant,
) -> Result<Vec<FitSample>, RoundTripError> {
    samples_by(frames, profile, variant, Seed::rule_inputs)
}

/// [`fit_samples`] of the pose-compensated seed, but every rule measured as the seed writes it
/// ([`Seed::rule_inputs_as`]).
fn seed_rule_samples(frames: &FitFrames, profile: &Profile) -> Result<Vec<FitSample>, RoundTripError> {
    samples_by(frames, profile, SeedVariant::PoseCompensated, |seed, f| seed.rule_inputs_as(f, true))
}

/// Each frame's rule inputs by `inputs` (from the `variant` seed calibrated on the frame's group,
/// and the frame's measures), with its truth and control flag.
fn samples_by(
    frames: &FitFrames,
    profile: &Profile,
    variant: SeedVariant,
    inputs: impl Fn(&Seed, &Features) -> RuleInputs + Sync,
) -> Result<Vec<FitSample>, RoundTripError> {
    let per_group: Result<Vec<Vec<FitSample>>, RoundTripError> = frames
        .groups
        .par_iter()
        .map(|(calibration, frames)| {
            let seed = Seed::new(profile, calibration, &Smoothing::None)
                .map_err(|e| RoundTripError::Seed(e.to_string()))?
                .with_variant(variant);
            Ok(frames
                .iter()
                .map(|f| FitSample {
                    inputs: inputs(&seed, &seed.measure(&f.landmarks)),
                    truth: f.truth,
                    control: f.control,
                })
                .collect())
        })
        .collect();
    Ok(per_group?.into_iter().flatten().collect())
}

/// Each frame's head-rotation ratios against its calibration, with the true pose (for the gains).
#[must_use]
pub fn pose_samples(frames: &FitFrames) -> Vec<PoseSample> {
    frames
        .groups
        .iter()
        .flat_map(|(calibration, frames)| {
            frames.iter().map(|f| PoseSample::new(&calibration.neutral, &measure(&f.landmarks), &f.pose))
        })
        .collect()
}

/// The zero-control frames of every identity, with the seed's eq. 14–16 pose under `profile`'s
/// gains, for the pose compensation's depths.
///
/// # Errors
/// The profile is unusable, or a calibration has no neutral points.
pub fn depth_groups(frames: &FitFrames, profile: &Profile) -> Result<Vec<DepthGroup>, RoundTripError> {
    frames
        .groups
        .iter()
        .map(|(calibration, frames)| {
            let seed = Seed::new(profile, calibration, &Smoothing::None)
                .map_err(|e| RoundTripError::Seed(e.to_string()))?;
            let points = calibration.points.as_ref().filter(|p| p.len() == COUNT);
            let points = points.ok_or_else(|| RoundTripError::Seed("a calibration without points".into()))?;
            Ok(DepthGroup {
                points: std::array::from_fn(|i| Vec2::from(points[i])),
                frames: frames
                    .iter()
                    .filter(|f| f.control)
                    .map(|f| (f.landmarks, seed.pose(&measure(&f.landmarks))))
                    .collect(),
            })
        })
        .collect()
}

/// Fits on `frames`, from the built-in geometric default: the rotation gains (when the spec's
/// samples are posed), the pose compensation's depths and camera distance (posed and not strict),
/// then θ and C on the rule inputs measured with those. Returns the fit and the samples it used.
///
/// # Errors
/// See [`fit::fit`]; a calibration without neutral points.
pub fn fit_on(frames: &FitFrames, spec: &FitSpec) -> Result<(Fitted, Vec<FitSample>), FitSetError> {
    let mut start = Profile::default();
    if spec.posed() {
        start.rotation = fit::fit_rotation(&pose_samples(frames), start.rotation);
        if spec.variant == SeedVariant::PoseCompensated {
            start.frontal = fit_frontal(&depth_groups(frames, &start)?, &start.frontal);
        }
    }
    let samples = fit_samples(frames, &start, spec.variant)?;
    let strict = spec.variant == SeedVariant::Strict;
    let settings = FitSettings { strict, ..FitSettings::default() };
    let mut fitted = fit::fit(&start, &samples, &settings)?;
    if !strict {
        // The seed's own measures of the rules our extension redefines, on the same
        // (pose-compensated) frames, for their strict θ.
        let seed_samples = seed_rule_samples(frames, &start)?;
        fitted.profile = fit::fit_strict_redefined(&fitted.profile, &seed_samples, &settings)?;
    }
    Ok((fitted, samples))
}

/// Generates the fit set and fits on it ([`fit_on`]).
///
/// # Errors
/// See [`fit_frames`] and [`fit_on`].
pub fn fit_profile(generator: &Generator, spec: &FitSpec) -> Result<Fitted, FitSetError> {
    Ok(fit_on(&fit_frames(generator, spec)?, spec)?.0)
}
