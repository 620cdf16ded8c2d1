//! The coordinate search for θ (seed §4, eq. 29–30): per rule output, `ignore`, `max` and
//! `amplifier` scanned on a grid and refined, within the range-coverage box, feasible on the
//! zero-control set first, then by least slack; mirror pairs share θ.

use rayon::prelude::*;

use super::fit_score::{ramps_of, residual, scored, FitError, FitSample, FitSettings};
use super::profile::{has_params, quantise, Profile};
use super::rel::RelParams;
use super::seed::{finish, ramped};
use crate::blendshape::{Blendshape, Weights};

/// The amplifier's range. §3.1 calls it an amplifier, so it only lifts small motions (≥ 1); below
/// 1 the fit bent MouthSmile and MouthFrown to u² and their own full expression read 0.05.
pub const AMPLIFIER_MIN: f32 = 1.0;
/// See [`AMPLIFIER_MIN`]; 4 is already a 4th root.
pub const AMPLIFIER_MAX: f32 = 4.0;

/// Range coverage: a rule's `max` is at most this times its own shape's full response (so a full
/// expression reads 1 or more; see `fit::fit`).
pub const MAX_PER_FULL: f64 = 1.0;
/// Range coverage: a rule's `ignore` is at most this times its own shape's full response. Tuned
/// on round-trip seed 5 with half the fit set frontal (`FitSpec::frontal_share`): 0.25, 0.15, 0.1
/// gave S+M skill at ±25° 0.422, 0.365, 0.319 and frontal mae_active 0.158, 0.147, 0.139.
pub const IGNORE_PER_FULL: f64 = 0.25;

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

/// The coordinate search for θ of `shapes` (and their mirrors), the rest of `start` kept; bias 0.
pub(super) fn fit_theta(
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
