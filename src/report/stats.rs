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
}

/// The headline numbers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// MAE over all samples of the strong and moderate blendshapes.
    pub mae_strong_moderate: f32,
    /// MAE over all samples of all 51.
    pub mae_all: f32,
    /// Mean of |Δyaw|, |Δpitch|, |Δroll| in degrees.
    pub pose_mae_deg: f32,
    /// The same for yaw, pitch and roll separately.
    pub pose_mae_yaw_pitch_roll_deg: [f32; 3],
}

/// The statistics of one blendshape from `(truth, recovered)` pairs.
#[must_use]
pub fn blendshape_stats(
    shape: Blendshape,
    class: ObservabilityClass,
    pairs: &[(f32, f32)],
) -> BlendshapeStats {
    let n = pairs.len().max(1) as f64;
    let errors = pairs.iter().map(|(t, r)| f64::from((t - r).abs()));
    let mae = (errors.clone().sum::<f64>() / n) as f32;
    let max_error = errors.fold(0.0, f64::max) as f32;
    let (mut right, mut decisive, mut active) = (0usize, 0usize, 0usize);
    for &(t, r) in pairs {
        if t > ACTIVE_TRUTH {
            active += 1;
            decisive += 1;
            right += usize::from(r > DETECTED);
        } else if t == 0.0 {
            decisive += 1;
            right += usize::from(r <= FALSE_ACTIVATION);
        }
    }
    BlendshapeStats {
        name: shape.seed_name().to_owned(),
        observability: class.letter(),
        mae,
        max_error,
        pearson: pearson(pairs),
        activation_accuracy: (decisive > 0).then(|| right as f32 / decisive as f32),
        active_samples: active,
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
}
