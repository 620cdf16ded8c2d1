//! Seed §4 "parameter determining": θ, every rule output's `rel` parameters, by least total slack
//! on samples with ground truth (eq. 29–30), then the global bias C on a zero-control set whose
//! outputs must stay below γ (eq. 31–32), giving g(x) = f(x|θ*) + C* (eq. 33).
//!
//! Slack: eq. 29 writes y'ᵢ = f(xᵢ|θ) + δᵢ and eq. 30 minimises Σ δᵢ; a signed sum is unbounded
//! below, so δᵢ is read as the absolute residual, summed over the 33 outputs θ drives (29 rules and
//! the 4 bindings, which is what the round trip scores). Held outputs are constant and left out.
//!
//! Optimiser: coordinate search, deterministic. For each rule output in seed order, each of
//! `ignore`, `max`, `amplifier` in turn is scanned on a grid over its feasible range, then refined
//! by golden-section search around the best grid point; a value is taken only when it lowers the
//! total slack, so the slack never rises. Several passes, because outputs interact (smile gates
//! frown, BrowsU_L and BrowsU_R share BrowsU_C). θ stays monotone: `ignore ≥ 0` (0 at neutral),
//! `max > ignore`, `amplifier` in [1, 4], so every ramp rises with its measure in the direction
//! the rule was designed for; the fit never flips a sign (seed §4: only the direction matters).

pub use super::fit_rotation::{fit_rotation, PoseSample};
use super::fit_score::{ramps_of, scored};
pub use super::fit_score::{slack, slack_of, FitError, FitSample, FitSettings, CONTROL_SHARE, GAMMA};
use super::fit_theta::fit_theta;
pub use super::fit_theta::{AMPLIFIER_MAX, AMPLIFIER_MIN, IGNORE_PER_FULL, MAX_PER_FULL};
use super::profile::{Profile, ProfileError, ALL_RULES, REDEFINED, RULE_OUTPUTS};
use super::seed::{finish, ramped};
use crate::blendshape::{Blendshape, Weights};

/// The fitted profile and what the fit measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    /// θ* and C*.
    pub profile: Profile,
    /// Mean slack per sample and scored output with the starting θ (bias 0).
    pub slack_start: f64,
    /// The same with θ*, bias 0.
    pub slack_theta: f64,
    /// The same with θ* and C*.
    pub slack_fitted: f64,
    /// The largest scored output over the zero-control set with θ* and C* (all but
    /// [`FitSettings::control_share`] of them are below γ).
    pub control_max: f32,
    /// The output that reads `control_max`.
    pub control_worst: Blendshape,
    /// Number of samples, of which `controls` are zero-control samples.
    pub samples: usize,
    /// Zero-control samples.
    pub controls: usize,
}

/// The outputs whose θ is fitted: the seed's rules, and unless strict our extensions.
fn fitted_rules(strict: bool) -> &'static [Blendshape] {
    if strict {
        &RULE_OUTPUTS
    } else {
        &ALL_RULES
    }
}

/// Fits θ (starting from `start`'s θ) and then C on `samples` (seed §4 eq. 29–33). Strict
/// (`settings.strict`), the [`REDEFINED`] rules' θ fitted is their strict θ
/// ([`Profile::strict_params`]).
///
/// # Errors
/// No samples, no zero-control samples, or no bias keeps the zero-control outputs below γ.
pub fn fit(start: &Profile, samples: &[FitSample], settings: &FitSettings) -> Result<Fitted, FitError> {
    if samples.is_empty() {
        return Err(FitError::NoSamples);
    }
    let controls: Vec<FitSample> = samples.iter().filter(|s| s.control).copied().collect();
    if controls.is_empty() {
        return Err(FitError::NoControl);
    }
    let strict = settings.strict;
    // Strict, the redefined rules' strict θ sits where every step below reads θ.
    let mut unbiased = if strict { strict_view(start)? } else { start.clone() };
    unbiased.bias = 0.0;
    let slack_start = slack_of(&unbiased, samples, strict)?;
    let mut profile = fit_theta(&unbiased, samples, settings, fitted_rules(strict))?;
    let slack_theta = slack_of(&profile, samples, strict)?;
    let (bias, control_max, control_worst) =
        fit_bias(&profile, &controls, settings.gamma, settings.control_share, strict)?;
    profile.bias = bias;
    let slack_fitted = slack_of(&profile, samples, strict)?;
    Ok(Fitted {
        profile: if strict { strict_view(&profile)? } else { profile },
        slack_start,
        slack_theta,
        slack_fitted,
        control_max,
        control_worst,
        samples: samples.len(),
        controls: controls.len(),
    })
}

/// Fits the strict θ of the [`REDEFINED`] rules (LipsTogether, LipsLowerDown_L/R: the seed's
/// own measures, which our extension replaces) on `seed_samples`, the same frames measured with
/// the seed's rules ([`super::Seed::rule_inputs_as`]), so `--seed-strict` with a profile fitted
/// by default reads them with θ fitted for them. The rest of `profile` is kept.
///
/// # Errors
/// No samples, or degenerate parameters.
pub fn fit_strict_redefined(
    profile: &Profile,
    seed_samples: &[FitSample],
    settings: &FitSettings,
) -> Result<Profile, FitError> {
    if seed_samples.is_empty() {
        return Err(FitError::NoSamples);
    }
    let mut view = strict_view(profile)?;
    let bias = view.bias;
    view.bias = 0.0;
    let mut fitted = fit_theta(&view, seed_samples, &FitSettings { strict: true, ..*settings }, &REDEFINED)?;
    fitted.bias = bias;
    Ok(strict_view(&fitted)?)
}

/// `profile` with the [`REDEFINED`] rules' θ and strict θ swapped (its own inverse).
fn strict_view(profile: &Profile) -> Result<Profile, ProfileError> {
    let mut view = profile.clone();
    for shape in REDEFINED {
        let (ours, seeds) =
            (profile.params(shape).expect("a rule"), profile.strict_params(shape).expect("a rule"));
        view.set_params(shape, seeds)?;
        view.set_strict_params(shape, ours)?;
    }
    Ok(view)
}

/// Eq. 31–32: each zero-control output is 0 up to its slack γ (eq. 31), so C* minimises the
/// control set's slack beyond γ, Σ max(0, g(x) − γ), on a 0.001 grid in [−0.1, 0.1], ties to the
/// smaller |C|; then it is lowered until every control output is below γ (both but for `share` of
/// the control outputs, the largest: extreme poses). So C* = 0 when θ* already
/// holds the controls below γ (the mean residual the fit used before pulled C down on posed
/// controls, whose outputs sit a little above their tiny truths). Returns C*, the largest control
/// output under it and which output that is.
fn fit_bias(
    profile: &Profile,
    controls: &[FitSample],
    gamma: f32,
    share: f32,
    strict: bool,
) -> Result<(f32, f32, Blendshape), FitError> {
    let ramps = ramps_of(profile)?;
    let scored = scored(strict);
    let raw: Vec<Weights> = controls.iter().map(|s| ramped(&ramps, &s.inputs)).collect();
    // The control slack beyond γ, less the allowed share's largest.
    let beyond = |bias: f32| -> f64 {
        let mut excess: Vec<f32> = raw
            .iter()
            .flat_map(|r| {
                let w = finish(*r, bias, strict);
                scored.iter().map(move |&b| (w[b] - gamma).max(0.0))
            })
            .collect();
        excess.sort_by(|a, b| b.total_cmp(a));
        let skip = (excess.len() as f32 * share).floor() as usize;
        excess.iter().skip(skip).map(|&e| f64::from(e)).sum()
    };
    // The largest control output but for `share` of them, and which output reads it.
    let worst_but = |bias: f32, share: f32| -> (f32, Blendshape) {
        let mut all: Vec<(f32, Blendshape)> = raw
            .iter()
            .flat_map(|r| {
                let w = finish(*r, bias, strict);
                scored.iter().map(move |&b| (w[b], b))
            })
            .collect();
        let skip = ((all.len() as f32 * share).floor() as usize).min(all.len().saturating_sub(1));
        if all.is_empty() {
            return (0.0, Blendshape::JawOpen);
        }
        let k = all.len() - 1 - skip;
        *all.select_nth_unstable_by(k, |a, b| a.0.total_cmp(&b.0)).1
    };
    let worst = |bias: f32| worst_but(bias, share);
    // Milli-units, outward from 0, so a tie keeps the smaller offset.
    let mut best = (beyond(0.0), 0_i32);
    for k in 1..=100 {
        for m in [-k, k] {
            let t = beyond(m as f32 * 1e-3);
            if t < best.0 {
                best = (t, m);
            }
        }
    }
    let mut m = best.1;
    while worst(m as f32 * 1e-3).0 >= gamma {
        if m <= -1000 {
            let (value, shape) = worst(-1.0);
            return Err(FitError::Control { shape, value, gamma });
        }
        m -= 1;
    }
    let bias = m as f32 * 1e-3;
    let (value, shape) = worst_but(bias, 0.0);
    Ok((bias, value, shape))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// JawOpen's measure is 0.25 × its truth; every other measure stays at neutral.
    fn linear_jaw(count: usize) -> Vec<FitSample> {
        (0..count)
            .map(|k| {
                let control = k % 3 == 2;
                let level = if control { 0.0 } else { (k % 10 + 1) as f32 / 10.0 };
                let mut inputs = [0.0; Blendshape::COUNT];
                inputs[Blendshape::JawOpen.index()] = 0.25 * level;
                FitSample { inputs, truth: Weights::NEUTRAL.with(Blendshape::JawOpen, level), control }
            })
            .collect()
    }

    #[test]
    fn a_linear_measure_is_recovered_with_no_slack() {
        let fitted = fit(&Profile::default(), &linear_jaw(90), &FitSettings::default()).unwrap();
        let p = fitted.profile.params(Blendshape::JawOpen).unwrap();
        // The default (ignore 0.01, max 0.25) leaves slack; the exact answer is ignore 0, max 0.25, linear.
        // Mean over 33 scored outputs, of which only JawOpen errs: the default's ≈ 4e-4.
        assert!(fitted.slack_start > 1e-4, "{}", fitted.slack_start);
        assert!(fitted.slack_fitted < fitted.slack_start / 20.0, "{} with {p:?}", fitted.slack_fitted);
        assert!(p.ignore < 1e-3 && (p.max - 0.25).abs() < 2e-3 && (p.amplifier - 1.0).abs() < 2e-2, "{p:?}");
        assert_eq!(fitted.profile.bias, 0.0);
        assert!(fitted.control_max < GAMMA);
    }

    #[test]
    fn no_samples_or_no_control_samples_are_errors() {
        let settings = FitSettings::default();
        assert!(matches!(fit(&Profile::default(), &[], &settings), Err(FitError::NoSamples)));
        let no_control: Vec<FitSample> = linear_jaw(9).into_iter().filter(|s| !s.control).collect();
        assert!(matches!(fit(&Profile::default(), &no_control, &settings), Err(FitError::NoControl)));
    }
}
