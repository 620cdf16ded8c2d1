//! A FLIP perceptual difference (LDR), written from the paper: Andersson et al., "FLIP: A
//! Difference Evaluator for Alternating Images", HPG 2020. Not bit-exact with NVIDIA's reference
//! code (which we do not copy); it follows the published pipeline and constants.

use super::raster::Raster;

/// Pixels per degree of visual angle: the paper's default viewing setup (0.7 m wide 4K monitor
/// seen from 0.7 m).
const PIXELS_PER_DEGREE: f32 = 67.0;
const QC: f32 = 0.7; // colour difference exponent
const PC: f32 = 0.4; // colour remapping break point
const PT: f32 = 0.95; // colour remapping value at the break point
const QF: f32 = 0.5; // feature difference exponent
const FEATURE_WIDTH_DEG: f32 = 0.082;

/// The per-pixel FLIP error map of `test` against `reference` (both 8-bit sRGB-coded rasters,
/// alpha composited over black), values in [0, 1].
#[must_use]
pub fn flip_map(reference: &Raster, test: &Raster) -> Vec<f32> {
    let (w, h) = (reference.width, reference.height);
    let prepare = |r: &Raster| {
        let ycxcz = to_ycxcz(r);
        let filtered = csf_filter(&ycxcz, w, h);
        let lab: Vec<[f32; 3]> =
            filtered.iter().map(|&c| hunt(lab_from_linear(linear_from_ycxcz(c)))).collect();
        let luminance: Vec<f32> = ycxcz.iter().map(|c| (c[0] + 16.0) / 116.0).collect();
        let (edges, points) = features(&luminance, w, h);
        (lab, edges, points)
    };
    let (lab_r, edge_r, point_r) = prepare(reference);
    let (lab_t, edge_t, point_t) = prepare(test);
    let cmax = hyab(hunt(lab_from_linear([0.0, 1.0, 0.0])), hunt(lab_from_linear([0.0, 0.0, 1.0]))).powf(QC);
    (0..w * h)
        .map(|i| {
            let dc = hyab(lab_r[i], lab_t[i]).powf(QC);
            let colour = if dc < PC * cmax {
                dc * PT / (PC * cmax)
            } else {
                PT + (dc - PC * cmax) / (cmax - PC * cmax) * (1.0 - PT)
            };
            let feature = (std::f32::consts::FRAC_1_SQRT_2
                * (edge_r[i] - edge_t[i]).abs().max((point_r[i] - point_t[i]).abs()))
            .powf(QF);
            colour.min(1.0).powf(1.0 - feature)
        })
        .collect()
}

/// The mean of [`flip_map`].
#[must_use]
pub fn flip_mean(reference: &Raster, test: &Raster) -> f32 {
    let map = flip_map(reference, test);
    (map.iter().map(|&v| f64::from(v)).sum::<f64>() / map.len().max(1) as f64) as f32
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

// sRGB (Rec. 709 primaries, D65) ↔ XYZ, IEC 61966-2-1.
fn xyz_from_linear([r, g, b]: [f32; 3]) -> [f32; 3] {
    [
        0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b,
        0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b,
        0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b,
    ]
}

fn linear_from_xyz([x, y, z]: [f32; 3]) -> [f32; 3] {
    [
        3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z,
        -0.969_266 * x + 1.876_010_8 * y + 0.041_556 * z,
        0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z,
    ]
}

const WHITE: [f32; 3] = [0.950_47, 1.0, 1.088_83];

fn ycxcz_from_xyz([x, y, z]: [f32; 3]) -> [f32; 3] {
    let (x, y, z) = (x / WHITE[0], y / WHITE[1], z / WHITE[2]);
    [116.0 * y - 16.0, 500.0 * (x - y), 200.0 * (y - z)]
}

fn linear_from_ycxcz([l, cx, cz]: [f32; 3]) -> [f32; 3] {
    let y = (l + 16.0) / 116.0;
    let x = cx / 500.0 + y;
    let z = y - cz / 200.0;
    linear_from_xyz([x * WHITE[0], y * WHITE[1], z * WHITE[2]]).map(|c| c.clamp(0.0, 1.0))
}

fn lab_from_linear(rgb: [f32; 3]) -> [f32; 3] {
    let [x, y, z] = xyz_from_linear(rgb);
    let f = |t: f32| if t > 0.008_856 { t.cbrt() } else { 7.787 * t + 16.0 / 116.0 };
    let (fx, fy, fz) = (f(x / WHITE[0]), f(y / WHITE[1]), f(z / WHITE[2]));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

fn hunt([l, a, b]: [f32; 3]) -> [f32; 3] {
    [l, 0.01 * l * a, 0.01 * l * b]
}

fn hyab(p: [f32; 3], q: [f32; 3]) -> f32 {
    (p[0] - q[0]).abs() + ((p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

fn to_ycxcz(r: &Raster) -> Vec<[f32; 3]> {
    let zero = vec![0.0; r.width * r.height];
    let one = vec![1.0; r.width * r.height];
    let get = |n: &str, d: &Vec<f32>| r.channel(n).map_or_else(|| d.clone(), <[f32]>::to_vec);
    let (red, green, blue, alpha) = (get("R", &zero), get("G", &zero), get("B", &zero), get("A", &one));
    (0..r.width * r.height)
        .map(|i| {
            let lin = [red[i], green[i], blue[i]]
                .map(|c| srgb_to_linear(c.clamp(0.0, 1.0)) * alpha[i].clamp(0.0, 1.0));
            ycxcz_from_xyz(xyz_from_linear(lin))
        })
        .collect()
}

/// Contrast sensitivity filtering: each opponent channel convolved with the paper's sum of
/// Gaussians (achromatic, red–green, blue–yellow), kernel normalised to sum 1.
fn csf_filter(image: &[[f32; 3]], w: usize, h: usize) -> Vec<[f32; 3]> {
    // (a1, b1, a2, b2) per channel, spatial-domain form of the CSF (paper §4.1)
    const PARAMS: [[f32; 4]; 3] =
        [[1.0, 0.0047, 0.0, 1e-5], [1.0, 0.0053, 0.0, 1e-5], [34.1, 0.04, 13.5, 0.025]];
    let b_max = 0.04_f32;
    let radius =
        (3.0 * (b_max / (2.0 * std::f32::consts::PI.powi(2))).sqrt() * PIXELS_PER_DEGREE).ceil() as i64;
    let mut out = vec![[0.0; 3]; w * h];
    for (c, &[a1, b1, a2, b2]) in PARAMS.iter().enumerate() {
        let pi2 = std::f32::consts::PI.powi(2);
        let g = |x: f32| {
            a1 * (std::f32::consts::PI / b1).sqrt() * (-pi2 * x * x / b1).exp()
                + a2 * (std::f32::consts::PI / b2).sqrt() * (-pi2 * x * x / b2).exp()
        };
        // The 2D kernel is not separable for a sum of Gaussians with a2 ≠ 0, so evaluate it
        // fully; at 67 ppd the radius is 10 px and goldens are ≤ 256², so this stays cheap.
        let mut kernel = Vec::new();
        for dy in -radius..=radius {
            for dx in -radius..=radius {
                let r = ((dx * dx + dy * dy) as f32).sqrt() / PIXELS_PER_DEGREE;
                kernel.push((dx, dy, g(r)));
            }
        }
        let total: f32 = kernel.iter().map(|k| k.2).sum();
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for &(dx, dy, k) in &kernel {
                    let sx = (x as i64 + dx).clamp(0, w as i64 - 1) as usize;
                    let sy = (y as i64 + dy).clamp(0, h as i64 - 1) as usize;
                    acc += k * image[sy * w + sx][c];
                }
                out[y * w + x][c] = acc / total;
            }
        }
    }
    out
}

/// Edge and point feature magnitudes of the luminance (paper §4.2): first and second derivatives
/// of a Gaussian of σ = ½ · 0.082° · ppd, positive and negative lobes each normalised to ±1.
fn features(lum: &[f32], w: usize, h: usize) -> (Vec<f32>, Vec<f32>) {
    let sigma = 0.5 * FEATURE_WIDTH_DEG * PIXELS_PER_DEGREE;
    let radius = (3.0 * sigma).ceil() as i64;
    let taps: Vec<i64> = (-radius..=radius).collect();
    let gauss: Vec<f32> = taps.iter().map(|&x| (-(x * x) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let normalise_lobes = |k: Vec<f32>| {
        let pos: f32 = k.iter().filter(|v| **v > 0.0).sum();
        let neg: f32 = -k.iter().filter(|v| **v < 0.0).sum::<f32>();
        k.into_iter().map(|v| if v > 0.0 { v / pos } else { v / neg.max(1e-12) }).collect::<Vec<f32>>()
    };
    let gsum: f32 = gauss.iter().sum();
    let smooth: Vec<f32> = gauss.iter().map(|g| g / gsum).collect();
    let d1 = normalise_lobes(taps.iter().zip(&gauss).map(|(&x, g)| -(x as f32) * g).collect());
    let d2 = normalise_lobes(
        taps.iter().zip(&gauss).map(|(&x, g)| ((x * x) as f32 / (sigma * sigma) - 1.0) * g).collect(),
    );
    let convolve = |src: &[f32], kx: &[f32], ky: &[f32]| {
        let mut tmp = vec![0.0; w * h];
        let mut out = vec![0.0; w * h];
        for y in 0..h {
            for x in 0..w {
                tmp[y * w + x] = taps
                    .iter()
                    .zip(kx)
                    .map(|(&d, k)| k * src[y * w + (x as i64 + d).clamp(0, w as i64 - 1) as usize])
                    .sum();
            }
        }
        for y in 0..h {
            for x in 0..w {
                out[y * w + x] = taps
                    .iter()
                    .zip(ky)
                    .map(|(&d, k)| k * tmp[(y as i64 + d).clamp(0, h as i64 - 1) as usize * w + x])
                    .sum();
            }
        }
        out
    };
    let ex = convolve(lum, &d1, &smooth);
    let ey = convolve(lum, &smooth, &d1);
    let px = convolve(lum, &d2, &smooth);
    let py = convolve(lum, &smooth, &d2);
    let edges = ex.iter().zip(&ey).map(|(a, b)| a.hypot(*b)).collect();
    let points = px.iter().zip(&py).map(|(a, b)| a.hypot(*b)).collect();
    (edges, points)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(w: usize, h: usize, rgb: [u8; 3]) -> Raster {
        let px: Vec<u8> = (0..w * h).flat_map(|_| [rgb[0], rgb[1], rgb[2], 255]).collect();
        Raster::from_rgba8(w, h, &px)
    }

    #[test]
    fn identical_images_have_zero_error_and_opposites_a_large_one() {
        let a = flat(24, 24, [120, 80, 60]);
        assert_eq!(flip_mean(&a, &a), 0.0);
        let black = flat(24, 24, [0, 0, 0]);
        let white = flat(24, 24, [255, 255, 255]);
        let big = flip_mean(&black, &white);
        assert!(big > 0.8 && big <= 1.0, "{big}");
        let near = flat(24, 24, [121, 80, 60]);
        let small = flip_mean(&a, &near);
        assert!(small > 0.0 && small < 0.05, "{small}");
    }

    #[test]
    fn an_edge_shift_is_seen_by_the_feature_term() {
        let stripes = |offset: usize| {
            let px: Vec<u8> = (0..32 * 32)
                .flat_map(|i| {
                    if (i % 32 + offset) / 8 % 2 == 0 {
                        [30, 30, 30, 255]
                    } else {
                        [220, 220, 220, 255]
                    }
                })
                .collect();
            Raster::from_rgba8(32, 32, &px)
        };
        let shifted = flip_mean(&stripes(0), &stripes(1));
        assert!(shifted > 0.1, "{shifted}");
    }
}
