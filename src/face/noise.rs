//! Gaussian landmark noise: σ in pixels or in units of the interocular distance, drawn by
//! Box–Muller over the counter-based hash, so noise is a pure function of (seed, frame, point).

use glam::Vec2;

use super::rng::{self, stream};

/// How much Gaussian noise to add to each landmark coordinate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Noise {
    /// No noise.
    #[default]
    None,
    /// σ in pixels, per coordinate.
    Pixels(f32),
    /// σ as a fraction of the outer-eye-corner distance 36–45 of the noiseless landmarks.
    Interocular(f32),
}

/// Why a noise level is not usable.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("noise σ must be a finite number ≥ 0, got {0}")]
pub struct BadNoise(pub f32);

impl Noise {
    /// Checks that σ is finite and not negative.
    ///
    /// # Errors
    /// [`BadNoise`] for NaN, infinite or negative σ.
    pub fn validated(self) -> Result<Self, BadNoise> {
        match self {
            Noise::Pixels(s) | Noise::Interocular(s) if !(s.is_finite() && s >= 0.0) => Err(BadNoise(s)),
            other => Ok(other),
        }
    }

    /// σ in pixels for landmarks whose interocular distance is `interocular_px`.
    #[must_use]
    pub fn sigma_px(self, interocular_px: f32) -> f32 {
        match self {
            Noise::None => 0.0,
            Noise::Pixels(s) => s,
            Noise::Interocular(s) => s * interocular_px,
        }
    }
}

/// The noise offset (pixels) of landmark `point` in sample `sample` under `seed`, for σ = 1.
///
/// One 64-bit hash gives both uniforms (24 bits each) and the transform runs in f32: the f64
/// version cost 3.4 µs of a 6.5 µs sample (68 logarithms, square roots and sine-cosines).
#[must_use]
pub fn unit_offset(seed: u64, sample: u64, point: usize) -> Vec2 {
    let h = rng::hash(seed, stream::NOISE, sample * 68 + point as u64);
    let scale = 1.0 / (1u32 << 24) as f32;
    // u1 in (0, 1] so the logarithm is finite; 24 bits cut the tails at 5.8σ (probability 1e-8).
    let u1 = ((h >> 40) as f32 + 1.0) * scale;
    let u2 = ((h >> 8) & 0xFF_FFFF) as f32 * scale;
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f32::consts::TAU * u2).sin_cos();
    Vec2::new(r * c, r * s)
}

/// Adds noise of σ `sigma_px` to every point.
pub fn apply(points: &mut [Vec2; 68], sigma_px: f32, seed: u64, sample: u64) {
    if sigma_px == 0.0 {
        return;
    }
    for (i, p) in points.iter_mut().enumerate() {
        *p += unit_offset(seed, sample, i) * sigma_px;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_sigmas_are_rejected() {
        assert!(Noise::Pixels(f32::NAN).validated().is_err());
        assert!(Noise::Interocular(-0.1).validated().is_err());
        assert!(Noise::Pixels(f32::INFINITY).validated().is_err());
        assert_eq!(Noise::Pixels(0.5).validated(), Ok(Noise::Pixels(0.5)));
        assert_eq!(Noise::Interocular(0.02).sigma_px(100.0), 2.0);
    }
}
