//! The seed fit's training set (seed §4): generated frontal, noise-free samples with ground truth,
//! each identity calibrated on its own one-second neutral lead-in exactly as the round trip does,
//! and the fit run on them (the library side of `yanimoji fit`).

use rayon::prelude::*;

use super::roundtrip::{calibrate_seed, group_identity, lead_in, RoundTripError, RoundTripSpec};
use crate::blendshape::{Blendshape, Weights};
use crate::face::rng;
use crate::face::{FaceParams, Generator, RandomExpression};
use crate::mapper::features::measure;
use crate::mapper::fit::{self, FitError, FitSample, FitSettings, Fitted, GAMMA};
use crate::mapper::profile::RULE_OUTPUTS;
use crate::mapper::Profile;

/// What to fit on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitSpec {
    /// Number of samples (calibration frames not counted).
    pub samples: usize,
    /// Seed of everything random.
    pub seed: u64,
    /// Samples sharing one random identity and its calibration.
    pub samples_per_identity: usize,
}

impl Default for FitSpec {
    fn default() -> Self {
        // 3000 samples: 125 identities, ≈ 34 sweep samples per rule output; the release fit takes
        // ≈ 2 s on 2 cores, so the shipped-profile test can re-fit it. Seed 2018 (the seed's year), not the round trip's default 1, so the identities the
        // fit sees are not the ones `roundtrip` measures.
        Self { samples: 3000, seed: 2018, samples_per_identity: 24 }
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

const LEVEL_STREAM: u64 = 24;
const RANDOM_OFFSET: u64 = 1 << 32;
const CONTROL_OFFSET: u64 = 2 << 32;

/// The truth of sample `index`. Three kinds in turn: (0) one rule output (round robin, seed order)
/// at a random level in (0, 1] alone, with its §3.9 binding partners made consistent (BrowsU_C =
/// 0.4·BrowsU_L, LipsPucker = LipsFunnel/2, EyeUp = EyeOpen); (1) a random sparse expression
/// drawn like the round trip's (1–4 shapes, weights 0.2–1); (2) a zero-control sample (eq. 31):
/// 1–4 shapes with weights below γ/2.
#[must_use]
pub fn sample_truth(seed: u64, index: usize) -> (Weights, bool) {
    use Blendshape as B;
    let i = index as u64;
    match index % 3 {
        0 => {
            let shape = RULE_OUTPUTS[(index / 3) % RULE_OUTPUTS.len()];
            let level = 1.0 - rng::unit(seed, LEVEL_STREAM, i) as f32;
            let mut w = Weights::NEUTRAL.with(shape, level);
            match shape {
                B::BrowsUL | B::BrowsUR => w[B::BrowsUC] = 0.8 * level / 2.0,
                B::LipsFunnel => w[B::LipsPucker] = level / 2.0,
                B::EyeOpenL => w[B::EyeUpL] = level,
                B::EyeOpenR => w[B::EyeUpR] = level,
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

/// Generates the fit samples: frontal, noise-free, anchored contour, a new random identity every
/// `samples_per_identity` samples with its own round-trip lead-in calibration.
///
/// # Errors
/// A point off the camera, or a calibration failure.
pub fn fit_samples(generator: &Generator, spec: &FitSpec) -> Result<Vec<FitSample>, RoundTripError> {
    let per = spec.samples_per_identity.max(1);
    let round_trip = RoundTripSpec {
        count: spec.samples,
        seed: spec.seed,
        max_yaw_deg: 0.0,
        max_pitch_deg: 0.0,
        max_roll_deg: 0.0,
        samples_per_identity: per,
        ..RoundTripSpec::default()
    };
    let groups: Vec<usize> = (0..spec.samples.div_ceil(per)).collect();
    let per_group: Result<Vec<Vec<FitSample>>, RoundTripError> = groups
        .par_iter()
        .map(|&g| {
            let identity = group_identity(&round_trip, g);
            let seed = calibrate_seed(&Profile::default(), &lead_in(generator, &round_trip, g, identity)?)?;
            (g * per..((g + 1) * per).min(spec.samples))
                .map(|i| {
                    let (truth, control) = sample_truth(spec.seed, i);
                    let params = FaceParams {
                        weights: truth,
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
                    let inputs = seed.rule_inputs(&measure(&sample.landmarks));
                    Ok(FitSample { inputs, truth, control })
                })
                .collect()
        })
        .collect();
    Ok(per_group?.into_iter().flatten().collect())
}

/// Generates the fit set and fits θ and C from the built-in geometric default.
///
/// # Errors
/// See [`fit_samples`] and [`fit::fit`].
pub fn fit_profile(generator: &Generator, spec: &FitSpec) -> Result<Fitted, FitSetError> {
    let samples = fit_samples(generator, spec)?;
    Ok(fit::fit(&Profile::default(), &samples, &FitSettings::default())?)
}
