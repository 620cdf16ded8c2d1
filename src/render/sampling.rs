//! Counter-based random numbers: every value is a pure function of (seed, pixel, sample, dimension),
//! so a render does not depend on thread count, tile size or scheduling.
//!
//! Samples are stratified per pair of dimensions with correlated multi-jittering (Kensler 2013,
//! "Correlated Multi-Jittered Sampling", Pixar tech memo 13-01): `n = cols × rows` points, one per
//! cell of an n×n grid's rows and columns, with an independent shuffle of the sample index per
//! dimension pair so that dimensions do not correlate with each other.

use glam::Vec2;

/// SplitMix64's finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
#[must_use]
pub fn mix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// A hash of several words, order-sensitive.
#[must_use]
pub fn hash(words: &[u64]) -> u64 {
    words.iter().fold(0x243F_6A88_85A3_08D3, |h, &w| mix64(h ^ w))
}

/// A uniform float in [0, 1) from the top 24 bits of a hash.
#[must_use]
pub fn unit_f32(bits: u64) -> f32 {
    (bits >> 40) as f32 * (1.0 / 16_777_216.0)
}

/// A pseudo-random permutation of `index` within `0..len`, keyed by `key`: a bijection on the next
/// power of two (xor, odd multiply and xor-shift are each invertible modulo 2^k), cycle-walked
/// until the value falls inside `len`.
#[must_use]
pub fn permute(index: u32, len: u32, key: u64) -> u32 {
    debug_assert!(index < len);
    if len <= 1 {
        return 0;
    }
    let bits = 32 - (len - 1).leading_zeros();
    let mask = if bits == 32 { u32::MAX } else { (1u32 << bits) - 1 };
    let k0 = key as u32;
    let k1 = (key >> 32) as u32 | 1;
    let mut x = index;
    loop {
        x ^= k0 & mask;
        x = x.wrapping_mul(k1) & mask;
        x ^= x >> (bits / 2 + 1);
        x = x.wrapping_mul(0x2C1B_3C6D | 1) & mask;
        x ^= (x >> (bits / 3 + 1)) & mask;
        if x < len {
            return x;
        }
    }
}

/// The sampler for one pixel: a seed, the pixel's linear index and the sample count.
#[derive(Clone, Copy, Debug)]
pub struct PixelSampler {
    key: u64,
    sample_count: u32,
    cols: u32,
}

impl PixelSampler {
    /// The sampler for pixel `pixel_index` of a render with `sample_count` samples per pixel.
    #[must_use]
    pub fn new(seed: u64, pixel_index: u64, sample_count: u32) -> Self {
        let sample_count = sample_count.max(1);
        // The most square factorisation cols × rows = n; a prime n degrades to n-rooks, still
        // stratified in x and in y.
        let mut cols = (sample_count as f32).sqrt() as u32;
        while cols > 1 && sample_count % cols != 0 {
            cols -= 1;
        }
        Self { key: hash(&[seed, pixel_index]), sample_count, cols: cols.max(1) }
    }

    /// The 2D point of sample `sample` for dimension pair `pair` (0 = the pixel's sub-position,
    /// 1 = the first light choice…), stratified over the pixel's samples.
    #[must_use]
    pub fn get_2d(&self, sample: u32, pair: u32) -> Vec2 {
        let n = self.sample_count;
        let key = mix64(self.key ^ u64::from(pair).wrapping_mul(0xD6E8_FEB8_6659_FD93));
        let s = permute(sample % n, n, key);
        let (cols, rows) = (self.cols, n / self.cols);
        let (sx, sy) = (s % cols, s / cols);
        let px = permute(sx, cols, mix64(key ^ 1));
        let py = permute(sy, rows, mix64(key ^ 2));
        let jx = unit_f32(mix64(key ^ (u64::from(s) << 8) ^ 3));
        let jy = unit_f32(mix64(key ^ (u64::from(s) << 8) ^ 4));
        let x = (sx as f32 + (py as f32 + jx) / rows as f32) / cols as f32;
        let y = (sy as f32 + (px as f32 + jy) / cols as f32) / rows as f32;
        Vec2::new(x.min(ONE_MINUS_EPS), y.min(ONE_MINUS_EPS))
    }

    /// An unstratified uniform number in [0, 1) for sample `sample`, dimension `dim` (used past
    /// the first bounces, where stratification no longer pays).
    #[must_use]
    pub fn get_1d(&self, sample: u32, dim: u32) -> f32 {
        unit_f32(hash(&[self.key, u64::from(sample), u64::from(dim) | 1 << 40]))
    }
}

const ONE_MINUS_EPS: f32 = 1.0 - f32::EPSILON / 2.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_permutation() {
        for len in [1u32, 2, 3, 7, 16, 17, 100] {
            let mut seen = vec![false; len as usize];
            for i in 0..len {
                let p = permute(i, len, 0x1234_5678_9ABC);
                assert!(!seen[p as usize], "len {len}: {p} twice");
                seen[p as usize] = true;
            }
        }
    }

    #[test]
    fn samples_are_stratified_in_rows_and_columns() {
        for n in [16u32, 12, 7] {
            let sampler = PixelSampler::new(7, 12345, n);
            let points: Vec<Vec2> = (0..n).map(|s| sampler.get_2d(s, 3)).collect();
            for axis in 0..2 {
                let mut strata: Vec<u32> =
                    points.iter().map(|p| (p[axis] * n as f32).floor() as u32).collect();
                strata.sort_unstable();
                assert_eq!(strata, (0..n).collect::<Vec<_>>(), "n {n} axis {axis}: one point per 1/n");
            }
            assert!(points.iter().all(|p| p.x >= 0.0 && p.x < 1.0 && p.y >= 0.0 && p.y < 1.0));
        }
    }

    #[test]
    fn pairs_and_pixels_differ_but_repeat_exactly() {
        let a = PixelSampler::new(1, 10, 16);
        let b = PixelSampler::new(1, 11, 16);
        assert_ne!(a.get_2d(0, 0), b.get_2d(0, 0));
        assert_ne!(a.get_2d(0, 0), a.get_2d(0, 1));
        assert_eq!(a.get_2d(5, 2), PixelSampler::new(1, 10, 16).get_2d(5, 2));
        let mean = (0..10_000).map(|s| a.get_1d(s, 9)).sum::<f32>() / 10_000.0;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
    }
}
