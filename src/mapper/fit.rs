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

use rayon::prelude::*;

pub use super::fit_rotation::{fit_rotation, PoseSample};
use super::profile::{
    has_params, quantise, role, Profile, ProfileError, Role, ALL_RULES, REDEFINED, RULE_OUTPUTS,
};
use super::rel::{Ramp, RelParams};
use super::seed::{finish, ramped, RuleInputs};
use crate::blendshape::{Blendshape, Weights};

/// Seed §4 eq. 31: "γ is recommended to be set smaller than 1e−1".
pub const GAMMA: f32 = 0.1;

/// The amplifier's range. §3.1 calls it an amplifier, so it only lifts small motions (≥ 1); below
/// 1 the fit bent MouthSmile and MouthFrown to u² and their own full expression read 0.05.
pub const AMPLIFIER_MIN: f32 = 1.0;
/// See [`AMPLIFIER_MIN`]; 4 is already a 4th root.
pub const AMPLIFIER_MAX: f32 = 4.0;

/// Range coverage: a rule's `max` is at most this times its own shape's full response (so a full
/// expression reads 1 or more; see [`fit`]).
pub const MAX_PER_FULL: f64 = 1.0;
/// Range coverage: a rule's `ignore` is at most this times its own shape's full response. Tuned
/// on round-trip seed 5 with half the fit set frontal (`FitSpec::frontal_share`): 0.25, 0.15, 0.1
/// gave S+M skill at ±25° 0.422, 0.365, 0.319 and frontal mae_active 0.158, 0.147, 0.139.
pub const IGNORE_PER_FULL: f64 = 0.25;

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
fn scored(strict: bool) -> Vec<Blendshape> {
    let held = |b: Blendshape| {
        role(b) == Role::Held
            || (strict
                && role(b) == Role::Extension
                && !matches!(b, Blendshape::LipsPucker | Blendshape::BrowsUC))
    };
    Blendshape::ALL.iter().copied().filter(|&b| !held(b)).collect()
}

/// The outputs whose θ is fitted: the seed's rules, and unless strict our extensions.
fn fitted_rules(strict: bool) -> &'static [Blendshape] {
    if strict {
        &RULE_OUTPUTS
    } else {
        &ALL_RULES
    }
}

fn residual(w: &Weights, truth: &Weights, scored: &[Blendshape]) -> f64 {
    scored.iter().map(|&b| f64::from((w[b] - truth[b]).abs())).sum()
}

fn ramps_of(profile: &Profile) -> Result<[Ramp; Blendshape::COUNT], ProfileError> {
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

/// A candidate's score, compared lexicographically: feasibility first, then slack.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
struct Score {
    violation: f32,
    total: f64,
}

impl Score {
    const WORST: Self = Self { violation: f32::INFINITY, total: f64::INFINITY };
}

/// The coordinate search's state: the current θ and every sample's ramped outputs under it.
struct Search<'a> {
    samples: &'a [FitSample],
    scored: Vec<Blendshape>,
    params: [Option<RelParams>; Blendshape::COUNT],
    raw: Vec<Weights>,
    gamma: f32,
    control_share: f32,
    strict: bool,
}

/// The value that all but `share` of `values` stay at or below (the largest when `share` is 0).
fn controls_quantile(values: &mut [f32], share: f32) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let skip = ((values.len() as f32 * share).floor() as usize).min(values.len() - 1);
    let k = values.len() - 1 - skip;
    *values.select_nth_unstable_by(k, f32::total_cmp).1
}

/// How a coordinate scan spaces its trial values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Spacing {
    /// Evenly.
    Linear,
    /// Evenly in the logarithm (for scale factors).
    Logarithmic,
}

impl Search<'_> {
    /// The score of output `shape`'s ramp replaced by `params` (bias 0): first how far its largest
    /// zero-control output is from below γ (eq. 31; its bindings never exceed it and its frown
    /// exclusion only lowers frown, so this output alone decides), then the total slack.
    fn score(&self, shape: Blendshape, params: RelParams) -> Score {
        let Ok(ramp) = params.ramp() else { return Score::WORST };
        let (a, b) = (shape, paired(shape));
        let (i, j) = (a.index(), b.index());
        // Fixed chunks combined in order: the same score on any thread count.
        let bound = self.gamma - 1e-3;
        let parts: Vec<(f64, Vec<f32>)> = self
            .samples
            .par_chunks(256)
            .zip(self.raw.par_chunks(256))
            .map(|(samples, raw)| {
                let mut controls = Vec::new();
                let mut total = 0.0;
                for (s, r) in samples.iter().zip(raw) {
                    let mut w = *r;
                    w[a] = ramp.apply(s.inputs[i]);
                    w[b] = ramp.apply(s.inputs[j]);
                    total += residual(&finish(w, 0.0, self.strict), &s.truth, &self.scored);
                    if s.control {
                        controls.push(w[a]);
                        if a != b {
                            controls.push(w[b]);
                        }
                    }
                }
                (total, controls)
            })
            .collect();
        let total = parts.iter().map(|p| p.0).sum();
        let mut controls: Vec<f32> = parts.into_iter().flat_map(|p| p.1).collect();
        // Strictly below γ, with a 0.001 margin, but for the allowed share of control outputs.
        let above = controls_quantile(&mut controls, self.control_share);
        Score { violation: (above - bound).max(0.0), total }
    }

    /// Scans one coordinate of `shape` over [lo, hi] with `spacing`, keeps the best value if it
    /// beats `current`; returns the new score.
    #[allow(clippy::too_many_arguments)]
    fn scan(
        &mut self,
        shape: Blendshape,
        settings: &FitSettings,
        lo: f64,
        hi: f64,
        spacing: Spacing,
        set: fn(RelParams, f32) -> RelParams,
        current: Score,
    ) -> Score {
        if hi.is_nan() || lo.is_nan() || hi <= lo {
            return current;
        }
        let base = self.params[shape.index()].expect("rule output");
        let at = |t: f64| {
            if spacing == Spacing::Logarithmic {
                (lo.ln() + t * (hi.ln() - lo.ln())).exp()
            } else {
                lo + t * (hi - lo)
            }
        };
        let eval = |s: &Self, t: f64| {
            let v = quantise(at(t));
            (s.score(shape, set(base, v)), v)
        };
        let n = settings.grid.max(2);
        let step = 1.0 / (n - 1) as f64;
        let mut best = (current, None::<f32>);
        let mut best_t = 0.0;
        for k in 0..n {
            let t = k as f64 * step;
            let (score, v) = eval(self, t);
            if score < best.0 {
                best = (score, Some(v));
                best_t = t;
            }
        }
        // Golden-section on [best − step, best + step].
        let (mut a, mut b) = ((best_t - step).max(0.0), (best_t + step).min(1.0));
        let ratio = 0.5 * (5.0_f64.sqrt() - 1.0);
        for _ in 0..settings.refine {
            let (c, d) = (b - ratio * (b - a), a + ratio * (b - a));
            let (fc, vc) = eval(self, c);
            let (fd, vd) = eval(self, d);
            for (score, v) in [(fc, vc), (fd, vd)] {
                if score < best.0 {
                    best = (score, Some(v));
                }
            }
            if fc <= fd {
                b = d;
            } else {
                a = c;
            }
        }
        if let Some(v) = best.1 {
            self.set(shape, set(base, v));
        }
        best.0
    }

    /// Takes `params` for `shape` and its pair.
    fn set(&mut self, shape: Blendshape, params: RelParams) {
        let ramp = params.ramp().expect("scored candidates are valid");
        for b in [shape, paired(shape)] {
            self.params[b.index()] = Some(params);
            for (s, r) in self.samples.iter().zip(&mut self.raw) {
                r[b] = ramp.apply(s.inputs[b.index()]);
            }
        }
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

/// The coordinate search for θ of `shapes` (and their mirrors), the rest of `start` kept; bias 0.
fn fit_theta(
    start: &Profile,
    samples: &[FitSample],
    settings: &FitSettings,
    shapes: &[Blendshape],
) -> Result<Profile, FitError> {
    let strict = settings.strict;
    let mut unbiased = start.clone();
    // Range coverage (§4: the samples cover "the domain as well as range of f"): minimal slack
    // alone would switch off a rule whose measure also moves under other shapes (the smile's
    // mouth width under stretch, dimple and jaw), so θ is kept where a full-strength expression
    // of the output's own shape reads 1 (`max` ≤ its measure, `MAX_PER_FULL`) and a quarter of it
    // is past the dead zone (`IGNORE_PER_FULL`).
    let boxes: Vec<(Blendshape, f64, f64)> = shapes
        .iter()
        .map(|&shape| {
            let (max_hi, ignore_hi) = match full_response(samples, shape) {
                Some(full) => (MAX_PER_FULL * full, IGNORE_PER_FULL * full),
                None => (f64::INFINITY, f64::INFINITY),
            };
            (shape, max_hi, ignore_hi)
        })
        .collect();
    for &(shape, max_hi, ignore_hi) in &boxes {
        let p = unbiased.params(shape).expect("rule output");
        let max = f64::from(p.max).min(max_hi);
        let ignore = f64::from(p.ignore).min(ignore_hi).min(max * 0.999);
        unbiased.set_params(shape, RelParams { ignore: quantise(ignore), max: quantise(max), ..p })?;
    }
    let ramps = ramps_of(&unbiased)?;
    let mut search = Search {
        samples,
        scored: scored(strict),
        params: std::array::from_fn(|i| Blendshape::from_index(i).and_then(|b| unbiased.params(b))),
        raw: samples.iter().map(|s| ramped(&ramps, &s.inputs)).collect(),
        gamma: settings.gamma,
        control_share: settings.control_share,
        strict,
    };
    for _ in 0..settings.passes {
        // A mirror pair is searched once, from its `_L` (or Left) member.
        for &(shape, max_hi, ignore_hi) in boxes.iter().filter(|(b, _, _)| paired(*b).index() >= b.index()) {
            let i = shape.index();
            // Without a full response on the samples, twice the largest change seen bounds it.
            let seen = samples
                .iter()
                .map(|s| s.inputs[i].max(s.inputs[paired(shape).index()]))
                .fold(0.0_f32, f32::max);
            let p = search.params[i].expect("rule output");
            let mut score = search.score(shape, p);
            // Eq. 31 before coverage: an output that fires on the zero-control set inside its box
            // (on posed samples: LipsTogether, LipsLowerDown, MouthSmile) is searched without the
            // box, so one rule does not force the global C down for all.
            let relaxed = score.violation > 0.0 || !max_hi.is_finite();
            let span = if relaxed { 2.0 * f64::from(seen.max(p.max)).max(1e-3) } else { max_hi };
            let min_gap = span * 1e-3;
            let hi = f64::from(p.max) - min_gap;
            let hi = if relaxed { hi } else { hi.min(ignore_hi) };
            score = search.scan(
                shape,
                settings,
                0.0,
                hi,
                Spacing::Linear,
                |p, v| RelParams { ignore: v, ..p },
                score,
            );
            let p = search.params[i].expect("rule output");
            let lo = f64::from(p.ignore) + min_gap;
            score = search.scan(
                shape,
                settings,
                lo,
                span,
                Spacing::Linear,
                |p, v| RelParams { max: v, ..p },
                score,
            );
            search.scan(
                shape,
                settings,
                f64::from(AMPLIFIER_MIN),
                f64::from(AMPLIFIER_MAX),
                Spacing::Logarithmic,
                |p, v| RelParams { amplifier: v, ..p },
                score,
            );
        }
    }
    let mut profile = unbiased;
    for &shape in shapes {
        profile.set_params(shape, search.params[shape.index()].expect("rule output"))?;
    }
    Ok(profile)
}

/// The rule output that shares `shape`'s θ: its mirror (the face and the fit set are left–right
/// symmetric, so a pair fitted apart only differs by the chance of which posed samples bound it);
/// `shape` itself for centre outputs.
fn paired(shape: Blendshape) -> Blendshape {
    let m = shape.mirror();
    if has_params(m) {
        m
    } else {
        shape
    }
}

/// The §3.9 partner an output's own shape comes with in the fit's sweeps (made consistent there).
fn partner(shape: Blendshape) -> Option<Blendshape> {
    use Blendshape as B;
    match shape {
        B::BrowsUL | B::BrowsUR => Some(B::BrowsUC),
        B::LipsFunnel => Some(B::LipsPucker),
        B::EyeUpL => Some(B::EyeOpenL),
        B::EyeUpR => Some(B::EyeOpenR),
        _ => None,
    }
}

/// The median of `shape`'s measure per unit weight over the samples where its own shape is at
/// least half on and no other shape is (its §3.9 partner aside): what a full-strength expression
/// reads. Pooled with its mirror's, which shares θ.
fn full_response(samples: &[FitSample], shape: Blendshape) -> Option<f64> {
    let alone = |s: &FitSample, shape: Blendshape| {
        s.truth.iter().all(|(b, w)| w == 0.0 || b == shape || Some(b) == partner(shape))
    };
    let pair = [shape, paired(shape)];
    let mut per_unit: Vec<f64> = pair[..if pair[1] == shape { 1 } else { 2 }]
        .iter()
        .flat_map(|&b| {
            samples
                .iter()
                .filter(move |s| s.truth[b] >= 0.5 && alone(s, b))
                .map(move |s| f64::from(s.inputs[b.index()] / s.truth[b]))
        })
        .collect();
    if per_unit.is_empty() {
        return None;
    }
    per_unit.sort_by(f64::total_cmp);
    let full = per_unit[per_unit.len() / 2];
    (full > 0.0).then_some(full)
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
