//! The seed's relativity function (§3.1) and the smoothing filters (§3.2, One Euro): properties that
//! must hold for any parameters.

use proptest::prelude::*;
use yanimoji::mapper::features::{Features, FEATURE_COUNT};
use yanimoji::mapper::rel::RelParams;
use yanimoji::mapper::smooth::{MovingAverage, OneEuro, OneEuroBank, OneEuroParams, Smoother, Smoothing};

proptest! {
    #[test]
    fn rel_is_zero_below_ignore_one_above_max_monotone_and_bounded(
        ignore in -0.5f32..0.5, span in 0.01f32..2.0, amplifier in 0.2f32..5.0,
        a in -3.0f32..3.0, b in -3.0f32..3.0,
    ) {
        let params = RelParams { ignore, max: ignore + span, amplifier };
        let ramp = params.ramp().unwrap();
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let (f_lo, f_hi) = (ramp.apply(lo), ramp.apply(hi));
        prop_assert!((0.0..=1.0).contains(&f_lo) && (0.0..=1.0).contains(&f_hi));
        prop_assert!(f_lo <= f_hi, "not monotone: f({lo}) = {f_lo} > f({hi}) = {f_hi}");
        if lo <= ignore { prop_assert_eq!(f_lo, 0.0); }
        if hi >= params.max { prop_assert_eq!(f_hi, 1.0); }
    }

    #[test]
    fn rel_measures_x_against_y(y in 0.1f32..10.0, change in -0.5f32..0.5) {
        let ramp = RelParams::linear(0.0, 0.5).ramp().unwrap();
        let x = y * (1.0 + change);
        // rel(x, y) is the ramp of the relative change x/y − 1 (§3.1: "relative magnitude of x against y").
        prop_assert!((ramp.rel(x, y) - ramp.apply(x / y - 1.0)).abs() < 1e-6);
        prop_assert!((ramp.rel(x, y) - (change / 0.5).clamp(0.0, 1.0)).abs() < 1e-4);
    }

    #[test]
    fn average_weights_sum_to_one_and_keep_a_constant(
        weights in proptest::collection::vec(0.0f32..10.0, 1..12), c in -100.0f32..100.0,
    ) {
        prop_assume!(weights.iter().sum::<f32>() > 1e-3);
        let mut average = MovingAverage::new(&weights).unwrap();
        let sum: f32 = average.weights().iter().sum();
        prop_assert!((sum - 1.0).abs() < 1e-5, "weights sum to {sum}");
        let constant = Features([c; FEATURE_COUNT]);
        for _ in 0..20 {
            let out = average.push(&constant);
            for v in out.0 {
                prop_assert!((v - c).abs() <= 1e-4 * c.abs().max(1.0), "{v} != {c}");
            }
        }
    }
}

#[test]
fn the_average_weights_the_newest_frame_first() {
    let mut average = MovingAverage::new(&[5.0, 3.0, 2.0]).unwrap();
    assert_eq!(average.weights(), &[0.5, 0.3, 0.2]);
    let frame = |v: f32| Features([v; FEATURE_COUNT]);
    // Partial window: the two weights seen so far renormalised, (0.5·2 + 0.3·1) / 0.8.
    average.push(&frame(1.0));
    let two = average.push(&frame(2.0));
    assert!((two.0[0] - 1.3 / 0.8).abs() < 1e-6);
    // Full window: 0.5·3 + 0.3·2 + 0.2·1 = 2.3.
    let three = average.push(&frame(3.0));
    assert!((three.0[0] - 2.3).abs() < 1e-6, "{}", three.0[0]);
    assert!(MovingAverage::new(&[]).is_err());
    assert!(MovingAverage::new(&[0.0, 0.0]).is_err());
    assert!(MovingAverage::new(&[1.0, -1.0]).is_err());
}

/// A deterministic uniform number in [−1, 1) from a counter (SplitMix64).
fn noise(i: u64) -> f64 {
    let mut z = i.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn std_dev(values: &[f64]) -> f64 {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
}

#[test]
fn one_euro_reduces_the_jitter_of_a_noisy_constant() {
    let mut filter = OneEuro::new(OneEuroParams::default()).unwrap();
    let (mut raw, mut smoothed) = (Vec::new(), Vec::new());
    for i in 0..600u64 {
        let x = 0.5 + 0.01 * noise(i);
        let y = filter.filter(i as f64 / 30.0, x);
        if i >= 60 {
            raw.push(x);
            smoothed.push(y);
        }
    }
    let (before, after) = (std_dev(&raw), std_dev(&smoothed));
    assert!(after < 0.6 * before, "jitter {before} → {after}");
    let mean = smoothed.iter().sum::<f64>() / smoothed.len() as f64;
    assert!((mean - 0.5).abs() < 0.002, "the filter must not bias a constant: {mean}");
}

#[test]
fn one_euro_tracks_a_step_and_beta_is_what_makes_it_fast() {
    let step = |beta: f64| {
        let mut filter = OneEuro::new(OneEuroParams { beta, ..OneEuroParams::default() }).unwrap();
        let mut out = 0.0;
        // 1 s at 0, then 6 frames (0.2 s) at 1.
        for i in 0..36u64 {
            out = filter.filter(i as f64 / 30.0, if i < 30 { 0.0 } else { 1.0 });
        }
        out
    };
    let fast = step(OneEuroParams::default().beta);
    let slow = step(0.0);
    assert!(fast > 0.95, "One Euro reached {fast} 0.2 s after a unit step");
    // beta = 0 is a plain 1 Hz low-pass: after 0.2 s it is near 1 − e^(−2π·0.2) ≈ 0.7, lagging.
    assert!(slow < 0.8 && slow > 0.5, "{slow}");
    assert!(OneEuro::new(OneEuroParams { min_cutoff_hz: 0.0, ..OneEuroParams::default() }).is_err());
}

#[test]
fn every_smoother_keeps_a_constant_sequence_fixed() {
    let constant = Features(std::array::from_fn(|i| i as f32 * 0.1 - 1.0));
    for smoothing in [Smoothing::None, Smoothing::uniform(3), Smoothing::OneEuro(OneEuroParams::default())] {
        let mut smoother = Smoother::new(&smoothing).unwrap();
        for i in 0..50 {
            let mut f = constant;
            smoother.apply(i as f64 / 30.0, &mut f);
            for (a, b) in f.0.iter().zip(constant.0) {
                assert!((a - b).abs() < 1e-5, "{smoothing:?}: {a} != {b}");
            }
        }
    }
}

#[test]
fn the_one_euro_bank_computes_what_single_filters_compute() {
    let params = OneEuroParams { min_cutoff_hz: 0.7, beta: 3.0, d_cutoff_hz: 1.2 };
    let mut bank = OneEuroBank::new(params).unwrap();
    let mut singles = [OneEuro::new(params).unwrap(); FEATURE_COUNT];
    for i in 0..200u64 {
        let t = i as f64 / 30.0 + 0.001 * noise(1000 + i).abs();
        let mut f =
            Features(std::array::from_fn(|k| (0.3 * noise(i * 31 + k as u64) + (k as f64) * 0.1) as f32));
        let expected: Vec<f32> =
            singles.iter_mut().zip(f.0).map(|(s, x)| s.filter(t, f64::from(x)) as f32).collect();
        bank.apply(t, &mut f);
        for (a, b) in f.0.iter().zip(&expected) {
            assert!((a - b).abs() < 1e-5, "frame {i}: {a} vs {b}");
        }
    }
}
