//! Pictures of a difference: a heat map, and resvg's expected | mask | actual strip.

use super::raster::Raster;

/// Per pixel, the largest channel difference in levels (infinite for NaN).
fn max_channel_difference(expected: &Raster, actual: &Raster) -> Vec<f32> {
    let mut out = vec![0.0_f32; expected.width * expected.height];
    for (name, e) in &expected.channels {
        let Some(a) = actual.channel(name) else { continue };
        for (o, (&e, &a)) in out.iter_mut().zip(e.iter().zip(a)) {
            let d = (a - e).abs() * expected.levels_per_unit;
            *o = o.max(if d.is_nan() { f32::INFINITY } else { d });
        }
    }
    out
}

/// An 8-bit RGBA heat map of the largest channel difference: black where equal, then blue →
/// yellow → red up to `full_scale_levels`, magenta for NaN.
#[must_use]
pub fn difference_heat_map(expected: &Raster, actual: &Raster, full_scale_levels: f32) -> Vec<u8> {
    max_channel_difference(expected, actual)
        .into_iter()
        .flat_map(|d| {
            if d.is_infinite() {
                return [255, 0, 255, 255];
            }
            if d == 0.0 {
                return [0, 0, 0, 255];
            }
            let t = (d / full_scale_levels).clamp(0.0, 1.0).sqrt();
            let (r, g, b) = if t < 0.5 {
                let s = t * 2.0;
                (s, s, 1.0 - s)
            } else {
                (1.0, 2.0 - t * 2.0, 0.0)
            };
            let code = |c: f32| (40.0 + c * 215.0) as u8;
            [code(r), code(g), code(b), 255]
        })
        .collect()
}

/// An 8-bit RGBA strip three images wide: expected | red mask of failing pixels | actual.
/// Returns `(width, height, pixels)`.
#[must_use]
pub fn expected_mask_actual_strip(
    expected: &Raster,
    actual: &Raster,
    max_channel_diff: f32,
) -> (usize, usize, Vec<u8>) {
    let (w, h) = (expected.width, expected.height);
    let diff = max_channel_difference(expected, actual);
    let (e, a) = (expected.to_display_rgba8(), actual.to_display_rgba8());
    let mut out = vec![0_u8; 3 * w * h * 4];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let row = y * 3 * w;
            out[(row + x) * 4..][..4].copy_from_slice(&e[i * 4..][..4]);
            let mask = if diff[i] > max_channel_diff { [255, 0, 0, 255] } else { [255, 255, 255, 255] };
            out[(row + w + x) * 4..][..4].copy_from_slice(&mask);
            out[(row + 2 * w + x) * 4..][..4].copy_from_slice(&a[i * 4..][..4]);
        }
    }
    (3 * w, h, out)
}
