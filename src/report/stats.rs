//! Per-blendshape error statistics of a round trip: MAE, max error, Pearson r, activation accuracy.

use serde::Serialize;

use crate::avatar::observability::ObservabilityClass;
use crate::blendshape::Blendshape;

/// A truth above this counts as an active shape.
pub const ACTIVE_TRUTH: f32 = 0.2;
/// An active shape counts as detected when the recovered weight exceeds this (half the activation
/// level, so a truth of 0.25 recovered as 0.19 is still a detection).
pub const DETECTED: f32 = 0.1;
/// An inactive shape (truth 0) is a false activation when the recovered weight exceeds this.
pub const FALSE_ACTIVATION: f32 = 0.2;

/// How well one blendshape was recovered.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlendshapeStats {
    /// Seed name.
    pub name: String,
    /// S, M, W or U from the avatar's observability table.
    pub observability: char,
    /// Mean absolute error over all samples.
    pub mae: f32,
    /// Largest absolute error.
    pub max_error: f32,
    /// Pearson correlation of truth and recovered; `None` when either is constant.
    pub pearson: Option<f32>,
    /// Fraction of decisive samples classified right (active: truth > 0.2 and recovered > 0.1;
    /// inactive: truth = 0 and recovered ≤ 0.2); `None` when no sample is decisive.
    pub activation_accuracy: Option<f32>,
    /// Samples where the truth was active.
    pub active_samples: usize,
    /// The MAE of the all-zero predictor on the same samples (the mean truth).
    pub mae_zero: f32,
    /// MAE over the samples whose truth is active (> 0.2); `None` when there are none.
    pub mae_active: Option<f32>,
    /// Share of the samples with truth 0 whose recovered weight exceeds 0.2; `None` when none.
    pub false_positive_rate: Option<f32>,
}

/// The headline numbers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// MAE over all samples of the strong and moderate blendshapes.
    pub mae_strong_moderate: f32,
    /// The same measure for the all-zero predictor on the same samples: what predicting
    /// "nothing moves" scores, since most (sample, shape) pairs are 0.
    pub mae_zero: f32,
    /// `1 − mae_strong_moderate / mae_zero`: above 0 the mapper beats predicting all zero.
    pub skill: f32,
    /// MAE over the (sample, S or M shape) pairs whose truth is active (> 0.2).
    pub mae_active: f32,
    /// Share of the (sample, S or M shape) pairs with truth 0 whose recovered weight exceeds 0.2.
    pub false_positive_rate: f32,
    /// The active half of the activation accuracy over the (sample, S or M shape) pairs: the
    /// share of active pairs (truth > 0.2) recovered above 0.1. The zero half is
    /// `1 − false_positive_rate`; pooled, the zeros (≈ 95 % of pairs) would swamp it.
    pub activation: f32,
    /// MAE over all samples of all 51.
    pub mae_all: f32,
    /// Mean of |Δyaw|, |Δpitch|, |Δroll| in degrees.
    pub pose_mae_deg: f32,
    /// The same for yaw, pitch and roll separately.
    pub pose_mae_yaw_pitch_roll_deg: [f32; 3],
}

/// Counts over (truth, recovered) pairs, poolable across blendshapes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tally {
    /// Pairs.
    pub pairs: usize,
    /// Σ |truth − recovered|.
    pub error_sum: f64,
    /// Σ truth (the all-zero predictor's error).
    pub truth_sum: f64,
    /// Pairs with an active truth (> [`ACTIVE_TRUTH`]).
    pub active: usize,
    /// Σ |truth − recovered| over the active pairs.
    pub active_error_sum: f64,
    /// Active pairs recovered above [`DETECTED`].
    pub detected: usize,
    /// Pairs with truth 0.
    pub zero: usize,
    /// Zero-truth pairs recovered above [`FALSE_ACTIVATION`].
    pub false_activations: usize,
}

impl Tally {
    /// Counts `pairs`.
    #[must_use]
    pub fn of(pairs: &[(f32, f32)]) -> Self {
        let mut t = Self::default();
        for &(truth, recovered) in pairs {
            let error = f64::from((truth - recovered).abs());
            t.pairs += 1;
            t.error_sum += error;
            t.truth_sum += f64::from(truth);
            if truth > ACTIVE_TRUTH {
                t.active += 1;
                t.active_error_sum += error;
                t.detected += usize::from(recovered > DETECTED);
            } else if truth == 0.0 {
                t.zero += 1;
                t.false_activations += usize::from(recovered > FALSE_ACTIVATION);
            }
        }
        t
    }

    /// The sum of two tallies.
    #[must_use]
    pub fn plus(self, o: Self) -> Self {
        Self {
            pairs: self.pairs + o.pairs,
            error_sum: self.error_sum + o.error_sum,
            truth_sum: self.truth_sum + o.truth_sum,
            active: self.active + o.active,
            active_error_sum: self.active_error_sum + o.active_error_sum,
            detected: self.detected + o.detected,
            zero: self.zero + o.zero,
            false_activations: self.false_activations + o.false_activations,
        }
    }

    fn ratio(num: f64, den: usize) -> Option<f32> {
        (den > 0).then(|| (num / den as f64) as f32)
    }

    /// Mean absolute error.
    #[must_use]
    pub fn mae(&self) -> f32 {
        Self::ratio(self.error_sum, self.pairs).unwrap_or(0.0)
    }

    /// The all-zero predictor's mean absolute error.
    #[must_use]
    pub fn mae_zero(&self) -> f32 {
        Self::ratio(self.truth_sum, self.pairs).unwrap_or(0.0)
    }

    /// MAE over the active pairs.
    #[must_use]
    pub fn mae_active(&self) -> Option<f32> {
        Self::ratio(self.active_error_sum, self.active)
    }

    /// Share of zero-truth pairs falsely activated.
    #[must_use]
    pub fn false_positive_rate(&self) -> Option<f32> {
        Self::ratio(self.false_activations as f64, self.zero)
    }

    /// Share of the active pairs detected.
    #[must_use]
    pub fn detection_rate(&self) -> Option<f32> {
        Self::ratio(self.detected as f64, self.active)
    }

    /// Decisive pairs classified right (active detected, zero not activated).
    #[must_use]
    pub fn activation_accuracy(&self) -> Option<f32> {
        let right = self.detected + self.zero - self.false_activations;
        Self::ratio(right as f64, self.active + self.zero)
    }
}

/// The statistics of one blendshape from `(truth, recovered)` pairs.
#[must_use]
pub fn blendshape_stats(
    shape: Blendshape,
    class: ObservabilityClass,
    pairs: &[(f32, f32)],
) -> BlendshapeStats {
    let t = Tally::of(pairs);
    let max_error = pairs.iter().map(|(t, r)| (t - r).abs()).fold(0.0, f32::max);
    BlendshapeStats {
        name: shape.seed_name().to_owned(),
        observability: class.letter(),
        mae: t.mae(),
        max_error,
        pearson: pearson(pairs),
        activation_accuracy: t.activation_accuracy(),
        active_samples: t.active,
        mae_zero: t.mae_zero(),
        mae_active: t.mae_active(),
        false_positive_rate: t.false_positive_rate(),
    }
}

/// Pearson's r; `None` when either side has no variance.
#[must_use]
pub fn pearson(pairs: &[(f32, f32)]) -> Option<f32> {
    let n = pairs.len() as f64;
    if n < 2.0 {
        return None;
    }
    let (mx, my) =
        pairs.iter().fold((0.0, 0.0), |(a, b), &(x, y)| (a + f64::from(x) / n, b + f64::from(y) / n));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for &(x, y) in pairs {
        let (dx, dy) = (f64::from(x) - mx, f64::from(y) - my);
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    (sxx > 1e-12 && syy > 1e-12).then(|| (sxy / (sxx * syy).sqrt()) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perfect_recovery_scores_perfectly() {
        let pairs = [(0.0, 0.0), (0.5, 0.5), (1.0, 1.0), (0.0, 0.0)];
        let s = blendshape_stats(Blendshape::JawOpen, ObservabilityClass::Strong, &pairs);
        assert_eq!((s.mae, s.max_error), (0.0, 0.0));
        assert!((s.pearson.unwrap() - 1.0).abs() < 1e-6);
        assert_eq!(s.activation_accuracy, Some(1.0));
        assert_eq!(s.active_samples, 2);
    }

    #[test]
    fn misses_false_activations_and_constant_outputs_are_scored() {
        let pairs = [(0.0, 0.5), (0.8, 0.0), (0.15, 0.0), (0.0, 0.0)];
        let s = blendshape_stats(Blendshape::JawOpen, ObservabilityClass::Strong, &pairs);
        assert!((s.mae - (0.5 + 0.8 + 0.15) / 4.0).abs() < 1e-6);
        assert_eq!(s.max_error, 0.8);
        // decisive: 3 (0.15 is neither active nor zero); right: only the last
        assert!((s.activation_accuracy.unwrap() - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(pearson(&[(0.0, 0.3), (1.0, 0.3)]), None);
        assert!(pearson(&[(0.0, 1.0), (1.0, 0.0), (0.5, 0.5)]).unwrap() < -0.99);
    }

    #[test]
    fn the_sparsity_honest_counts_score_the_zero_and_the_perfect_predictor() {
        let truth = [0.0, 0.0, 0.0, 0.5, 0.9, 0.15, 0.0, 0.0];
        let zero: Vec<(f32, f32)> = truth.iter().map(|&t| (t, 0.0)).collect();
        let t = Tally::of(&zero);
        assert!((t.mae() - t.mae_zero()).abs() < 1e-7 && (t.mae_zero() - 1.55 / 8.0).abs() < 1e-6);
        assert!((t.mae_active().unwrap() - 0.7).abs() < 1e-6, "the two truths above 0.2");
        assert_eq!((t.false_positive_rate(), t.detection_rate()), (Some(0.0), Some(0.0)));
        let perfect: Vec<(f32, f32)> = truth.iter().map(|&t| (t, t)).collect();
        let p = Tally::of(&perfect);
        assert_eq!((p.mae(), p.mae_active(), p.detection_rate()), (0.0, Some(0.0), Some(1.0)));
        // One false activation of five zero truths, one missed of two active ones.
        let noisy = [
            (0.0, 0.3),
            (0.0, 0.2),
            (0.0, 0.0),
            (0.5, 0.05),
            (0.9, 0.8),
            (0.15, 0.0),
            (0.0, 0.0),
            (0.0, 0.1),
        ];
        let n = Tally::of(&noisy).plus(Tally::default());
        assert_eq!((n.false_positive_rate(), n.detection_rate()), (Some(0.2), Some(0.5)));
        assert!((n.mae_active().unwrap() - 0.275).abs() < 1e-6);
        assert_eq!(Tally::default().mae_active(), None);
    }
}
