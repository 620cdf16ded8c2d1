//! The seed's relativity function (§3.1): how far a measure has moved from its calibrated value,
//! as a weight in [0, 1] with a dead zone (`ignore`) and a saturation point (`max`).

use serde::{Deserialize, Serialize};

/// The per-output parameters of `rel` (seed §3.1 eq. 1), part of the profile θ (§4).
///
/// The seed names them but does not give the formula; ours (documented in `docs/seed-mapping.md`):
/// with `r` the relative change of the measure, `u = (r − ignore) / (max − ignore)` clamped to
/// [0, 1], and `rel = u^(1/amplifier)`. So `rel` is 0 up to `ignore` (the de-noising dead zone),
/// 1 from `max` on ("holds to 1"), monotone in between, and `amplifier > 1` lifts small motions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RelParams {
    /// Relative change ignored as noise (the seed's `ignoreRatio`).
    pub ignore: f32,
    /// Relative change at which the output reaches 1.
    pub max: f32,
    /// Curve exponent: 1 is linear, above 1 rises faster at first.
    pub amplifier: f32,
}

/// Why a [`RelParams`] cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RelParamsError {
    /// A parameter is NaN or infinite.
    #[error("rel parameters must be finite (ignore {ignore}, max {max}, amplifier {amplifier})")]
    NotFinite {
        /// `ignore` as given.
        ignore: f32,
        /// `max` as given.
        max: f32,
        /// `amplifier` as given.
        amplifier: f32,
    },
    /// `max` is not above `ignore`, or `amplifier` is not positive.
    #[error("rel parameters need max > ignore and amplifier > 0 (ignore {ignore}, max {max}, amplifier {amplifier})")]
    Degenerate {
        /// `ignore` as given.
        ignore: f32,
        /// `max` as given.
        max: f32,
        /// `amplifier` as given.
        amplifier: f32,
    },
}

impl RelParams {
    /// Linear parameters (`amplifier` 1).
    #[must_use]
    pub const fn linear(ignore: f32, max: f32) -> Self {
        Self { ignore, max, amplifier: 1.0 }
    }

    /// Checks the parameters and precomputes the ramp.
    ///
    /// # Errors
    /// A non-finite value, `max ≤ ignore` or `amplifier ≤ 0`.
    pub fn ramp(&self) -> Result<Ramp, RelParamsError> {
        let Self { ignore, max, amplifier } = *self;
        if !(ignore.is_finite() && max.is_finite() && amplifier.is_finite()) {
            return Err(RelParamsError::NotFinite { ignore, max, amplifier });
        }
        if max <= ignore || amplifier <= 0.0 {
            return Err(RelParamsError::Degenerate { ignore, max, amplifier });
        }
        Ok(Ramp { ignore, inv_span: 1.0 / (max - ignore), exponent: 1.0 / amplifier })
    }
}

/// A checked [`RelParams`] with its constants precomputed (no division per frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    ignore: f32,
    inv_span: f32,
    exponent: f32,
}

impl Ramp {
    /// The ramp applied to a relative change `r`: 0 up to `ignore`, 1 from `max`, monotone between.
    /// A NaN `r` (a degenerate face) gives 0, never NaN.
    #[must_use]
    #[inline]
    pub fn apply(&self, r: f32) -> f32 {
        let u = (r - self.ignore) * self.inv_span;
        if u.is_nan() || u <= 0.0 {
            0.0
        } else if u >= 1.0 {
            1.0
        } else if self.exponent == 1.0 {
            u
        } else {
            u.powf(self.exponent)
        }
    }

    /// Seed §3.1 eq. 1, `rel(x, y, …)`: the relative magnitude of `x` against its reference `y`,
    /// `r = x / y − 1`. Swap the arguments (`rel(y, x)`) to measure a decrease.
    #[must_use]
    #[inline]
    pub fn rel(&self, x: f32, y: f32) -> f32 {
        self.apply(x / y - 1.0)
    }

    /// The ramp on a plain difference `x − y`, for measures whose neutral value is near 0 (a lip gap,
    /// a signed angle, a sideways offset) where the ratio of §3.1 would be ill-conditioned.
    #[must_use]
    #[inline]
    pub fn delta(&self, x: f32, y: f32) -> f32 {
        self.apply(x - y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_parameters_are_refused() {
        assert!(RelParams::linear(0.2, 0.2).ramp().is_err());
        assert!(RelParams::linear(0.0, f32::NAN).ramp().is_err());
        assert!(RelParams { ignore: 0.0, max: 1.0, amplifier: 0.0 }.ramp().is_err());
    }

    #[test]
    fn the_amplifier_lifts_small_motions_but_keeps_the_ends() {
        let linear = RelParams::linear(0.0, 1.0).ramp().unwrap();
        let lifted = RelParams { ignore: 0.0, max: 1.0, amplifier: 2.0 }.ramp().unwrap();
        assert!((lifted.apply(0.25) - 0.5).abs() < 1e-6);
        assert!(lifted.apply(0.25) > linear.apply(0.25));
        assert_eq!(lifted.apply(1.0), 1.0);
        assert_eq!(lifted.apply(0.0), 0.0);
        assert_eq!(linear.apply(f32::NAN), 0.0);
    }
}
