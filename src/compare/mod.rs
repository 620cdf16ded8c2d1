//! Image comparison for golden tests: exact first, then a per-case tolerance; verdicts, and the
//! difference pictures a person looks at.

mod flip;
mod raster;
mod visual;

pub use flip::{flip_map, flip_mean};
pub use raster::{DecodeError, Raster};
pub use visual::{difference_heat_map, expected_mask_actual_strip};

use serde::{Deserialize, Serialize};

/// How far an image may differ from its golden and still pass. Differences are in *levels*:
/// 8-bit code values for PNG, linear units for EXR (see [`Raster::levels_per_unit`]).
/// # Example
/// ```
/// use yanimoji::{compare, Raster, Tolerance, Verdict};
/// let golden = Raster::from_rgba8(2, 1, &[10, 20, 30, 255, 40, 50, 60, 255]);
/// let actual = Raster::from_rgba8(2, 1, &[10, 20, 31, 255, 40, 50, 60, 255]);
/// let loose = Tolerance { max_failing_fraction: 0.5, max_mean_diff: 1.0, ..Tolerance::default() };
/// assert_eq!(compare(&golden, &golden, &Tolerance::default()).verdict(), Verdict::Identical);
/// assert_eq!(compare(&golden, &actual, &loose).verdict(), Verdict::WithinTolerance);
/// let strict = Tolerance { max_channel_diff: 0.0, max_failing_fraction: 0.0, ..Tolerance::default() };
/// assert_eq!(compare(&golden, &actual, &strict).verdict(), Verdict::Different);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tolerance {
    /// A pixel *fails* when any channel differs by more than this.
    pub max_channel_diff: f32,
    /// The largest fraction of failing pixels that still passes.
    pub max_failing_fraction: f64,
    /// No channel of any pixel may differ by more than this, whatever the fraction.
    pub hard_cap: f32,
    /// The largest mean absolute channel difference (levels) that still passes: catches global
    /// shifts, such as a 1 % exposure change, that stay under the per-pixel threshold.
    pub max_mean_diff: f64,
    /// When set, the FLIP mean (PNG cases only) must not exceed it.
    pub flip_mean: Option<f32>,
}

impl Default for Tolerance {
    /// One level per channel on at most 0.1 % of pixels (Filament and typst use similar gates),
    /// nothing beyond 32 levels, a mean difference under 0.05 levels, no FLIP gate.
    fn default() -> Self {
        Self {
            max_channel_diff: 1.0,
            max_failing_fraction: 0.001,
            hard_cap: 32.0,
            max_mean_diff: 0.05,
            flip_mean: None,
        }
    }
}

/// The measured differences between an actual image and its golden.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// The decoded pixels are equal in every channel.
    pub identical: bool,
    /// Largest channel difference in levels (infinite when a value is NaN or a channel is missing).
    pub max_diff: f32,
    /// Mean absolute channel difference in levels.
    pub mean_diff: f64,
    /// Fraction of pixels with any channel over `max_channel_diff`.
    pub failing_fraction: f64,
    /// Pixels whose value is NaN or infinite in the actual image.
    pub non_finite_pixels: usize,
    /// FLIP mean, when the tolerance asks for it.
    pub flip_mean: Option<f32>,
    /// Why the comparison failed; empty when it passed.
    pub failures: Vec<String>,
}

/// The outcome of a comparison.
/// # Example
/// ```
/// use yanimoji::{compare, Raster, Tolerance, Verdict};
/// let image = Raster::from_rgba8(1, 1, &[1, 2, 3, 255]);
/// assert_eq!(compare(&image, &image, &Tolerance::default()).verdict(), Verdict::Identical);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Byte-for-byte equal decoded pixels.
    Identical,
    /// Different, but within the tolerance.
    WithinTolerance,
    /// Outside the tolerance.
    Different,
}

impl Comparison {
    /// The verdict these measurements give.
    #[must_use]
    pub fn verdict(&self) -> Verdict {
        if self.identical {
            Verdict::Identical
        } else if self.failures.is_empty() {
            Verdict::WithinTolerance
        } else {
            Verdict::Different
        }
    }
}

/// Compares `actual` with `expected`: exact equality first; only if that fails, the tolerance.
/// # Example
/// ```
/// use yanimoji::{compare, Raster, Tolerance};
/// let (a, b) = (Raster::from_rgba8(1, 1, &[0, 0, 0, 255]), Raster::from_rgba8(2, 1, &[0; 8]));
/// let different_size = compare(&a, &b, &Tolerance::default());
/// assert!(!different_size.failures.is_empty());
/// ```
#[must_use]
pub fn compare(expected: &Raster, actual: &Raster, tolerance: &Tolerance) -> Comparison {
    let mut failures = Vec::new();
    if (expected.width, expected.height) != (actual.width, actual.height) {
        failures.push(format!(
            "size {}×{} differs from the golden's {}×{}",
            actual.width, actual.height, expected.width, expected.height
        ));
        return Comparison {
            identical: false,
            max_diff: f32::INFINITY,
            mean_diff: f64::INFINITY,
            failing_fraction: 1.0,
            non_finite_pixels: 0,
            flip_mean: None,
            failures,
        };
    }
    let names = |r: &Raster| r.channels.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    if names(expected) != names(actual) {
        failures.push(format!("channels {:?} differ from the golden's {:?}", names(actual), names(expected)));
    }
    let pixels = expected.width * expected.height;
    let scale = expected.levels_per_unit;
    let mut failing = vec![false; pixels];
    let mut non_finite = vec![false; pixels];
    let mut identical = failures.is_empty();
    let (mut max_diff, mut sum_diff, mut count) = (0.0_f32, 0.0_f64, 0_usize);
    for (name, expected_values) in &expected.channels {
        let Some(actual_values) = actual.channel(name) else { continue };
        for (i, (&e, &a)) in expected_values.iter().zip(actual_values).enumerate() {
            if e.to_bits() != a.to_bits() {
                identical = false;
            }
            // Equal infinities (the depth of background pixels) are equal values; NaN never is.
            let diff = if a == e {
                0.0
            } else if a.is_finite() && e.is_finite() {
                (a - e).abs() * scale
            } else {
                non_finite[i] |= !a.is_finite();
                f32::INFINITY
            };
            max_diff = max_diff.max(diff);
            sum_diff += f64::from(diff.min(1e30));
            count += 1;
            failing[i] |= diff > tolerance.max_channel_diff;
        }
    }
    let mean_diff = sum_diff / count.max(1) as f64;
    let failing_fraction = failing.iter().filter(|&&f| f).count() as f64 / pixels.max(1) as f64;
    let non_finite_pixels = non_finite.iter().filter(|&&f| f).count();
    let flip = tolerance
        .flip_mean
        .filter(|_| !identical && expected.levels_per_unit == 255.0)
        .map(|_| flip_mean(expected, actual));
    if !identical {
        if non_finite_pixels > 0 {
            failures.push(format!("{non_finite_pixels} pixel(s) are NaN or infinite"));
        }
        if failing_fraction > tolerance.max_failing_fraction {
            failures.push(format!(
                "{:.4} % of pixels differ by more than {} level(s) (allowed {:.4} %)",
                failing_fraction * 100.0,
                tolerance.max_channel_diff,
                tolerance.max_failing_fraction * 100.0
            ));
        }
        if max_diff > tolerance.hard_cap && non_finite_pixels == 0 {
            failures
                .push(format!("a channel differs by {max_diff} levels (hard cap {})", tolerance.hard_cap));
        }
        if mean_diff > tolerance.max_mean_diff {
            failures
                .push(format!("mean difference {mean_diff:.4} levels (allowed {})", tolerance.max_mean_diff));
        }
        if let (Some(measured), Some(allowed)) = (flip, tolerance.flip_mean) {
            if measured > allowed {
                failures.push(format!("FLIP mean {measured:.4} (allowed {allowed})"));
            }
        }
    }
    Comparison {
        identical,
        max_diff,
        mean_diff,
        failing_fraction,
        non_finite_pixels,
        flip_mean: flip,
        failures,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A shaded disc on a dark background, sRGB-coded like a real render.
    fn render_like(exposure: f32, shift_x: i32) -> Raster {
        let (w, h) = (64_usize, 64_usize);
        let px: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                let x = (i % w) as f32 + 0.5 - shift_x as f32 - 32.0;
                let y = (i / w) as f32 + 0.5 - 32.0;
                let r2 = (x * x + y * y) / (24.0 * 24.0);
                let linear = if r2 < 1.0 { 0.8 * (1.0 - r2).sqrt() * exposure } else { 0.02 };
                let srgb = |l: f32| {
                    let l = l.clamp(0.0, 1.0);
                    let s = if l <= 0.003_130_8 { 12.92 * l } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 };
                    (s * 255.0).round() as u8
                };
                [srgb(linear), srgb(linear * 0.7), srgb(linear * 0.5), 255]
            })
            .collect();
        Raster::from_rgba8(w, h, &px)
    }

    #[test]
    fn identical_images_are_identical() {
        let a = render_like(1.0, 0);
        let c = compare(&a, &a.clone(), &Tolerance::default());
        assert_eq!(c.verdict(), Verdict::Identical);
        assert_eq!(c.max_diff, 0.0);
    }

    #[test]
    fn one_channel_off_by_one_level_is_within_tolerance() {
        let a = render_like(1.0, 0);
        let mut b = a.clone();
        b.channels.iter_mut().find(|(n, _)| n == "G").unwrap().1[2080] += 1.0 / 255.0;
        let c = compare(&a, &b, &Tolerance::default());
        assert_eq!(c.verdict(), Verdict::WithinTolerance, "{:?}", c.failures);
        assert!((c.max_diff - 1.0).abs() < 1e-3);
    }

    #[test]
    fn one_percent_exposure_is_caught_by_the_mean() {
        let c = compare(&render_like(1.0, 0), &render_like(1.01, 0), &Tolerance::default());
        assert_eq!(c.verdict(), Verdict::Different);
        assert!(c.failures.iter().any(|f| f.contains("mean difference")), "{:?}", c.failures);
    }

    #[test]
    fn a_one_pixel_shift_fails() {
        let c = compare(&render_like(1.0, 0), &render_like(1.0, 1), &Tolerance::default());
        assert_eq!(c.verdict(), Verdict::Different);
        assert!(c.failing_fraction > 0.01, "{}", c.failing_fraction);
    }

    #[test]
    fn a_nan_pixel_fails_even_under_a_loose_tolerance() {
        let a = render_like(1.0, 0);
        let mut b = a.clone();
        b.levels_per_unit = 1.0;
        let mut a = a;
        a.levels_per_unit = 1.0;
        b.channels[0].1[100] = f32::NAN;
        let loose = Tolerance {
            max_failing_fraction: 0.5,
            hard_cap: f32::MAX,
            max_mean_diff: f64::MAX,
            ..Tolerance::default()
        };
        let c = compare(&a, &b, &loose);
        assert_eq!(c.verdict(), Verdict::Different);
        assert_eq!(c.non_finite_pixels, 1);
    }

    #[test]
    fn equal_infinities_match_but_a_new_infinity_does_not() {
        let mut a = render_like(1.0, 0);
        a.levels_per_unit = 1.0;
        a.channels[0].1[0] = f32::INFINITY;
        let mut b = a.clone();
        b.channels[1].1[5] += 1e-4;
        let c = compare(&a, &b, &Tolerance::default());
        assert_eq!(c.verdict(), Verdict::WithinTolerance, "{:?}", c.failures);
        b.channels[0].1[1] = f32::INFINITY;
        assert_eq!(compare(&a, &b, &Tolerance::default()).verdict(), Verdict::Different);
    }

    #[test]
    fn a_size_or_channel_mismatch_fails() {
        let a = render_like(1.0, 0);
        let small = Raster::from_rgba8(2, 2, &[0; 16]);
        assert_eq!(compare(&a, &small, &Tolerance::default()).verdict(), Verdict::Different);
        let mut fewer = a.clone();
        fewer.channels.pop();
        assert_eq!(compare(&a, &fewer, &Tolerance::default()).verdict(), Verdict::Different);
    }

    #[test]
    fn the_flip_gate_applies_when_asked() {
        let gated = Tolerance {
            flip_mean: Some(0.001),
            max_mean_diff: 10.0,
            max_failing_fraction: 1.0,
            ..Tolerance::default()
        };
        let c = compare(&render_like(1.0, 0), &render_like(1.03, 0), &gated);
        let measured = c.flip_mean.expect("measured");
        assert!(measured > 0.001, "{measured}");
        assert!(c.failures.iter().any(|f| f.contains("FLIP")), "{:?}", c.failures);
    }

    #[test]
    fn heat_map_and_strip_have_the_right_shape() {
        let (a, b) = (render_like(1.0, 0), render_like(1.0, 1));
        assert_eq!(difference_heat_map(&a, &b, 32.0).len(), 64 * 64 * 4);
        let (w, h, strip) = expected_mask_actual_strip(&a, &b, 1.0);
        assert_eq!((w, h, strip.len()), (192, 64, 192 * 64 * 4));
        assert!(strip.chunks(4).any(|p| p == [255, 0, 0, 255]), "some pixels masked red");
    }
}
