//! Counter-based randomness: every draw is a pure function of (seed, stream, index), so any frame
//! of any sequence can be made alone, on any thread, with byte-identical results.
//!
//! The mixer is SplitMix64's finaliser (Steele, Lea, Flood, "Fast splittable pseudorandom number
//! generators", OOPSLA 2014), constants as published.

/// Independent streams, one per use, so adding draws to one never shifts another.
pub mod stream {
    /// Landmark noise.
    pub const NOISE: u64 = 1;
    /// Random identities.
    pub const IDENTITY: u64 = 2;
    /// Random expressions.
    pub const EXPRESSION: u64 = 3;
    /// Sequence event timing.
    pub const EVENTS: u64 = 4;
    /// Sequence head motion.
    pub const HEAD_MOTION: u64 = 5;
}

const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function: a bijective 64-bit mix.
#[must_use]
pub const fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 64-bit draw number `index` of `stream` under `seed`.
#[must_use]
pub const fn hash(seed: u64, stream: u64, index: u64) -> u64 {
    let key = mix64(seed.wrapping_add(GOLDEN_GAMMA)) ^ mix64(stream.wrapping_mul(GOLDEN_GAMMA));
    mix64(key.wrapping_add(index.wrapping_add(1).wrapping_mul(GOLDEN_GAMMA)))
}

/// A uniform draw in [0, 1) with 53 random bits.
#[must_use]
pub fn unit(seed: u64, stream: u64, index: u64) -> f64 {
    (hash(seed, stream, index) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A cursor over one stream: successive draws `index, index + 1, …` of (seed, stream).
#[derive(Clone, Copy, Debug)]
pub struct Draws {
    seed: u64,
    stream: u64,
    next: u64,
}

impl Draws {
    /// Draws of `stream` under `seed` starting at `first`.
    #[must_use]
    pub const fn new(seed: u64, stream: u64, first: u64) -> Self {
        Self { seed, stream, next: first }
    }

    /// The next uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        let u = unit(self.seed, self.stream, self.next);
        self.next += 1;
        u
    }

    /// The next uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// The next integer in 0..n (n > 0), by multiply-shift (bias below 2⁻³² for small n).
    pub fn below(&mut self, n: u64) -> u64 {
        let h = hash(self.seed, self.stream, self.next);
        self.next += 1;
        ((u128::from(h) * u128::from(n)) >> 64) as u64
    }

    /// The next standard normal (Box–Muller, cosine branch; one pair of uniforms per draw).
    pub fn normal(&mut self) -> f64 {
        let (z, _) = box_muller(self.unit(), self.unit());
        z
    }
}

/// Box–Muller: two independent standard normals from two uniforms in [0, 1). `u1` is mapped to
/// (0, 1] so the logarithm is finite.
#[must_use]
pub fn box_muller(u1: f64, u2: f64) -> (f64, f64) {
    let r = (-2.0 * (1.0 - u1).ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    (r * c, r * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_pure_and_streams_differ() {
        assert_eq!(hash(7, 1, 3), hash(7, 1, 3));
        assert_ne!(hash(7, 1, 3), hash(7, 2, 3));
        assert_ne!(hash(7, 1, 3), hash(8, 1, 3));
        assert_ne!(hash(7, 1, 3), hash(7, 1, 4));
        let mut d = Draws::new(7, 1, 3);
        assert_eq!(d.unit(), unit(7, 1, 3));
        assert_eq!(d.unit(), unit(7, 1, 4));
    }

    #[test]
    fn uniforms_have_the_right_mean_and_spread() {
        let n = 100_000;
        let mut d = Draws::new(1, stream::NOISE, 0);
        let xs: Vec<f64> = (0..n).map(|_| d.unit()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        // U[0,1): mean 1/2, variance 1/12; 5 standard errors.
        assert!((mean - 0.5).abs() < 5.0 * (1.0f64 / 12.0 / n as f64).sqrt(), "{mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "{var}");
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
        let mut counts = [0u32; 6];
        for _ in 0..60_000 {
            counts[d.below(6) as usize] += 1;
        }
        assert!(counts.iter().all(|&c| (9_500..10_500).contains(&c)), "{counts:?}");
    }

    #[test]
    fn box_muller_stays_finite_at_the_ends() {
        let (a, b) = box_muller(0.0, 0.0);
        assert_eq!((a, b), (0.0, 0.0));
        let (a, _) = box_muller(1.0 - f64::EPSILON, 0.25);
        assert!(a.is_finite());
    }
}
