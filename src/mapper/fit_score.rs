//! What the seed fit (§4, `fit.rs`) minimises: the samples with ground truth, the search
//! settings, the outputs scored and the slack (eq. 29–30).

use super::profile::{role, Profile, ProfileError, Role};
use super::rel::{Ramp, RelParams};
use super::seed::{finish, ramped, RuleInputs};
use crate::blendshape::{Blendshape, Weights};

/// Seed §4 eq. 31: "γ is recommended to be set smaller than 1e−1".
pub const GAMMA: f32 = 0.1;

/// Eq. 31: the share of zero-control outputs allowed at or above γ ([`FitSettings::control_share`]).
/// On the posed fit set the largest 1 % are extreme poses the compensation leaves a residue on
/// (0.03–0.05 in the brow, jaw and lip measures at |yaw|, |pitch| near 30°, against under 0.006
/// frontally); bounding them all switched JawLeft/Right, LipsTogether and the brows' ramps off.
/// Tuned on round-trip seed 5 (0, 0.005, 0.01, 0.02: S+M skill ±25° 0.185, 0.212, 0.224, 0.161).
pub const CONTROL_SHARE: f32 = 0.01;

/// One sample with ground truth: the rule inputs a calibrated seed mapper measured on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitSample {
    /// The argument of every rule output's ramp ([`super::Seed::rule_inputs`]).
    pub inputs: RuleInputs,
    /// The weights that made the face (y').
    pub truth: Weights,
    /// Part of the zero-control set (every truth weight below γ), eq. 31.
    pub control: bool,
}

/// How hard the optimiser searches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitSettings {
    /// Passes over all rule outputs.
    pub passes: usize,
    /// Grid points per coordinate scan.
    pub grid: usize,
    /// Golden-section steps after the grid.
    pub refine: usize,
    /// Bound on every zero-control output (eq. 31).
    pub gamma: f32,
    /// The share of zero-control outputs allowed at or above γ (eq. 31's slack γᵢ read as a bound
    /// on all but the worst few): a few posed controls the pose compensation leaves a residue on
    /// would otherwise set every rule's dead zone.
    pub control_share: f32,
    /// The seed as written (`--seed-strict`): our extension rules are held at 0 and not fitted.
    pub strict: bool,
}

impl Default for FitSettings {
    fn default() -> Self {
        // 3 passes so coupled outputs (smile → frown, BrowsU_L/R → BrowsU_C) settle; 24 + 16 points
        // per coordinate. The bundled fit then takes ≈ 2 s in release on 2 cores.
        Self { passes: 3, grid: 24, refine: 16, gamma: GAMMA, control_share: CONTROL_SHARE, strict: false }
    }
}

/// Why a fit could not run.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// No samples at all.
    #[error("no fit samples")]
    NoSamples,
    /// No zero-control samples to learn C from.
    #[error("no zero-control samples (eq. 31) to learn the bias C from")]
    NoControl,
    /// No bias in [−1, 0.1] keeps every zero-control output below γ.
    #[error("{shape} reads {value:.3} on a zero-control sample whatever the bias; γ is {gamma}")]
    Control {
        /// The worst output.
        shape: Blendshape,
        /// Its value at bias −1.
        value: f32,
        /// The bound.
        gamma: f32,
    },
    /// A fitted parameter set was refused (a bug).
    #[error(transparent)]
    Profile(#[from] ProfileError),
}

/// The outputs θ and C drive: rules and bindings, seed order; strict, our extensions are held
/// (LipsPucker is bound).
pub(super) fn scored(strict: bool) -> Vec<Blendshape> {
    let held = |b: Blendshape| {
        role(b) == Role::Held
            || (strict
                && role(b) == Role::Extension
                && !matches!(b, Blendshape::LipsPucker | Blendshape::BrowsUC))
    };
    Blendshape::ALL.iter().copied().filter(|&b| !held(b)).collect()
}

pub(super) fn residual(w: &Weights, truth: &Weights, scored: &[Blendshape]) -> f64 {
    scored.iter().map(|&b| f64::from((w[b] - truth[b]).abs())).sum()
}

pub(super) fn ramps_of(profile: &Profile) -> Result<[Ramp; Blendshape::COUNT], ProfileError> {
    let placeholder = RelParams::linear(0.0, 1.0).ramp().expect("valid");
    let mut ramps = [placeholder; Blendshape::COUNT];
    for (shape, params) in profile.rules() {
        ramps[shape.index()] = params.ramp().map_err(|source| ProfileError::Rel { shape, source })?;
    }
    Ok(ramps)
}

/// Mean slack per sample and scored output of `profile` (its θ and C) on `samples`.
///
/// # Errors
/// Degenerate profile parameters.
pub fn slack(profile: &Profile, samples: &[FitSample]) -> Result<f64, ProfileError> {
    slack_of(profile, samples, false)
}

/// [`slack`], of the seed as written when `strict`.
///
/// # Errors
/// Degenerate profile parameters.
pub fn slack_of(profile: &Profile, samples: &[FitSample], strict: bool) -> Result<f64, ProfileError> {
    let ramps = ramps_of(profile)?;
    let scored = scored(strict);
    let total: f64 = samples
        .iter()
        .map(|s| residual(&finish(ramped(&ramps, &s.inputs), profile.bias, strict), &s.truth, &scored))
        .sum();
    Ok(total / (samples.len().max(1) * scored.len()) as f64)
}
