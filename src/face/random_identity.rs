//! Random identities for the generator: each of the seven shape parameters an independent normal
//! with the landmark model's prior σ, truncated.

use crate::landmark_model::identity::{Identity, SIGMA};

use super::rng::{stream, Draws};

/// Truncation of [`Identity::random`], in σ.
pub const TRUNCATE_SIGMA: f32 = 2.0;

// An inherent method defined beside the generator's random streams, so that the landmark model
// (which the mapper uses too) carries no random-number code.
impl Identity {
    /// Identity number `index` under `seed`: each parameter an independent normal with the
    /// [`SIGMA`] of its field, truncated to ±[`TRUNCATE_SIGMA`]·σ by rejection.
    #[must_use]
    pub fn random(seed: u64, index: u64) -> Self {
        let mut draws = Draws::new(seed, stream::IDENTITY, index * 1024);
        let sigma = SIGMA.to_array();
        Self::from_array(sigma.map(|s| {
            // Rejection leaves ≈ 4.6 % of draws; 100 tries fail with probability 1e-133.
            let z = (0..100).map(|_| draws.normal()).find(|z| z.abs() <= f64::from(TRUNCATE_SIGMA));
            s * z.unwrap_or(0.0) as f32
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_identities_follow_the_documented_distribution() {
        let n = 20_000;
        let draws: Vec<[f32; 7]> = (0..n).map(|i| Identity::random(9, i).to_array()).collect();
        for (k, &s) in SIGMA.to_array().iter().enumerate() {
            let xs: Vec<f32> = draws.iter().map(|a| a[k]).collect();
            assert!(xs.iter().all(|x| x.abs() <= 2.0 * s + 1e-7));
            let mean = xs.iter().sum::<f32>() / n as f32;
            let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / n as f32).sqrt();
            // A normal truncated at ±2σ has standard deviation 0.8796σ.
            assert!((sd / s - 0.8796).abs() < 0.02, "param {k}: {sd} vs {s}");
            assert!(mean.abs() < 0.03 * s, "param {k}: mean {mean}");
        }
        assert_eq!(Identity::random(9, 3), Identity::random(9, 3));
    }
}
