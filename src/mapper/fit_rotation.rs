//! Seed §4 eq. 28 for the rotation (§3.5): the yaw and pitch gains fitted to samples with a known
//! head pose, apart from the θ and C search of [`super::fit`].

use super::features::{Feature, Features};
use super::profile::{quantise, RotationParams};
use crate::pose::HeadPose;

/// One sample's head-rotation ratios against its calibration (eq. 16: `h − h₀`; eq. 14:
/// `v/v₀ − 1`) and the true yaw and pitch, for the rotation gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSample {
    /// eq. 16's ratio less its neutral value.
    pub horizontal: f32,
    /// eq. 14's ratio over its neutral value, less 1.
    pub vertical: f32,
    /// True yaw, degrees.
    pub yaw_deg: f32,
    /// True pitch, degrees.
    pub pitch_deg: f32,
}

impl PoseSample {
    /// From a frame's measures `f`, its calibration's `neutral` and the true pose.
    #[must_use]
    pub fn new(neutral: &Features, f: &Features, truth: &HeadPose) -> Self {
        Self {
            horizontal: f[Feature::HorizontalRotation] - neutral[Feature::HorizontalRotation],
            vertical: f[Feature::VerticalRotation] / neutral[Feature::VerticalRotation] - 1.0,
            yaw_deg: truth.yaw,
            pitch_deg: truth.pitch,
        }
    }
}

/// Seed §4 eq. 28 for the rotation (§3.5): the yaw and pitch gains that minimise the total
/// absolute angle error on `samples`, each by a log-spaced scan of [0.05, 20] and golden-section
/// refinement; the range is kept. Samples without rotation leave the gains as in `start`.
#[must_use]
pub fn fit_rotation(samples: &[PoseSample], start: RotationParams) -> RotationParams {
    let gain = |ratio: fn(&PoseSample) -> (f32, f32), current: f32| -> f32 {
        let cost = |g: f64| -> f64 {
            samples
                .iter()
                .map(|s| {
                    let (x, truth) = ratio(s);
                    ((g * f64::from(x)).atan().to_degrees() - f64::from(truth)).abs()
                })
                .sum()
        };
        if samples.iter().all(|s| ratio(s).1 == 0.0) {
            return current;
        }
        let (lo, hi) = (0.05_f64.ln(), 20.0_f64.ln());
        let n = 48;
        let step = (hi - lo) / f64::from(n - 1);
        let best =
            (0..n).map(|k| lo + f64::from(k) * step).min_by(|a, b| cost(a.exp()).total_cmp(&cost(b.exp())));
        let best = best.expect("a non-empty grid");
        let (mut a, mut b) = (best - step, best + step);
        let ratio_g = 0.5 * (5.0_f64.sqrt() - 1.0);
        for _ in 0..32 {
            let (c, d) = (b - ratio_g * (b - a), a + ratio_g * (b - a));
            if cost(c.exp()) <= cost(d.exp()) {
                b = d;
            } else {
                a = c;
            }
        }
        quantise((0.5 * (a + b)).exp())
    };
    RotationParams {
        yaw_gain: gain(|s| (s.horizontal, s.yaw_deg), start.yaw_gain),
        pitch_gain: gain(|s| (s.vertical, s.pitch_deg), start.pitch_gain),
        ..start
    }
}
