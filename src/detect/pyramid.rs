//! The detector's image pyramids, as dlib computes them: bilinear resizing of RGB images,
//! `pyramid_down<6>` (each level 5/6 the size of the one before), `pyramid_up` (the 2× upsampling
//! behind Python's `upsample_num_times`), and the maps between their coordinate systems.
//!
//! Pixel values and sizes match dlib exactly, including its float rounding, because the fHOG
//! features (and so the scores) are computed from them.

use super::simd::avx2_dispatch;
use super::types::FaceBox;

/// An 8-bit RGB image stored as three planes (red, green, blue), each row-major. Planes make
/// the per-channel loops of resizing and gradients simple and vectorisable; the values are the
/// same as dlib's interleaved `rgb_pixel` images.
#[derive(Clone, Default)]
pub(crate) struct Planar {
    pub width: usize,
    pub height: usize,
    pub channels: [Vec<u8>; 3],
}

impl Planar {
    /// Splits interleaved RGB bytes (`width × height × 3`, row by row) into planes.
    pub(crate) fn from_interleaved(width: usize, height: usize, data: &[u8]) -> Self {
        let mut channels: [Vec<u8>; 3] = std::array::from_fn(|_| vec![0; width * height]);
        let [r, g, b] = &mut channels;
        for (((px, r), g), b) in data.chunks_exact(3).zip(r).zip(g).zip(b) {
            (*r, *g, *b) = (px[0], px[1], px[2]);
        }
        Self { width, height, channels }
    }
}

/// Where each output column of a bilinear resize samples, as dlib's `resize_image` for RGB
/// images steps it: columns in groups of four while the group's last right neighbour is
/// inside the image, with positions stepped in `float` (its SIMD loop); the rest (`tail`)
/// stepped in `double`.
struct ColumnPlan {
    left: Vec<usize>,
    right: Vec<usize>,
    /// Weights of the left and right columns in the SIMD part.
    inv_frac: Vec<f32>,
    frac: Vec<f32>,
    /// Fractions of the columns after it, in `double`.
    tail: Vec<f64>,
    /// SIMD columns whose right sample is not the next column's left one.
    unshared: Vec<usize>,
}

impl ColumnPlan {
    fn new(in_w: usize, out_w: usize) -> Self {
        let x_scale = (in_w as f64 - 1.0) / (out_w.max(2) as f64 - 1.0);
        let last = in_w - 1;
        let mut plan = Self {
            left: vec![],
            right: vec![],
            inv_frac: vec![],
            frac: vec![],
            tail: vec![],
            unshared: vec![],
        };
        let start = -4.0 * x_scale;
        let mut lanes: [f32; 4] = std::array::from_fn(|k| (start + k as f64 * x_scale) as f32);
        let step = (4.0 * x_scale) as f32;
        while plan.left.len() < out_w {
            for lane in &mut lanes {
                *lane += step;
            }
            // dlib converts with truncation (`simd4i(simd4f)`); the positions are never negative.
            let lefts = lanes.map(|x| x as i64);
            if lefts[3] + 1 >= in_w as i64 {
                break;
            }
            for (&x, &left) in lanes.iter().zip(&lefts).take(out_w - plan.left.len()) {
                let left = left.max(0) as usize;
                let frac = x - left as f32;
                plan.push(left, left + 1);
                plan.inv_frac.push(1.0 - frac);
                plan.frac.push(frac);
            }
        }
        let mut x = -x_scale + plan.left.len() as f64 * x_scale;
        while plan.left.len() < out_w {
            x += x_scale;
            let left = (x.floor().max(0.0) as usize).min(last);
            plan.push(left, (left + 1).min(last));
            plan.tail.push(x - left as f64);
        }
        let simd = plan.simd();
        plan.unshared = (0..simd).filter(|&c| c + 1 == simd || plan.left[c + 1] != plan.right[c]).collect();
        plan
    }

    fn push(&mut self, left: usize, right: usize) {
        self.left.push(left);
        self.right.push(right);
    }

    /// Output columns in the SIMD part.
    fn simd(&self) -> usize {
        self.frac.len()
    }
}

/// One source row's values at the SIMD columns' left and right samples, as `f32`.
struct Gathered {
    row: usize,
    left: Vec<f32>,
    right: Vec<f32>,
    /// The whole source row as `f32`.
    converted: Vec<f32>,
}

impl Gathered {
    fn new(n: usize) -> Self {
        Self { row: usize::MAX, left: vec![0.0; n], right: vec![0.0; n], converted: Vec::new() }
    }

    /// Gathers source row `row` (`values`), converting it to `f32` first in one vectorised
    /// pass so the gathers are plain loads.
    #[inline(always)]
    fn fill(&mut self, row: usize, values: &[u8], plan: &ColumnPlan) {
        self.row = row;
        self.converted.clear();
        self.converted.extend(values.iter().map(|&v| f32::from(v)));
        for (l, &li) in self.left.iter_mut().zip(&plan.left) {
            *l = self.converted[li];
        }
        // A right sample is mostly the next column's left one.
        let n = self.left.len();
        if n > 0 {
            self.right[..n - 1].copy_from_slice(&self.left[1..]);
        }
        for &c in &plan.unshared {
            self.right[c] = self.converted[plan.right[c]];
        }
    }
}

/// Makes `slots` hold source rows `top` and `bottom` (reusing what is there: consecutive output
/// rows share source rows) and returns their indices.
#[inline(always)]
fn fetch(
    slots: &mut [Gathered; 2],
    top: usize,
    bottom: usize,
    plane: &[u8],
    width: usize,
    plan: &ColumnPlan,
) -> (usize, usize) {
    let row_of = |r: usize| &plane[r * width..][..width];
    let upper = match slots.iter().position(|g| g.row == top) {
        Some(i) => i,
        None => {
            let i = usize::from(slots[0].row == bottom);
            slots[i].fill(top, row_of(top), plan);
            i
        }
    };
    let lower = if slots[upper].row == bottom {
        upper
    } else {
        let other = 1 - upper;
        if slots[other].row != bottom {
            slots[other].fill(bottom, row_of(bottom), plan);
        }
        other
    };
    (upper, lower)
}

/// `v as i32 as u8` for `0 ≤ v < 2²²` (dlib's truncating conversion), with float operations
/// only: Rust's saturating float-to-int cast does not vectorise on SSE2.
#[inline(always)]
fn truncate_to_byte(v: f32) -> u8 {
    // Adding 2²³ leaves the integer part in the mantissa's low bits, rounded to nearest.
    const MAGIC: f32 = 8_388_608.0;
    let nearest = (v + MAGIC) - MAGIC;
    let floor = if nearest > v { nearest - 1.0 } else { nearest };
    ((floor + MAGIC).to_bits() & 0xFF) as u8
}

avx2_dispatch! {
    /// dlib's `resize_image(in, out, interpolate_bilinear())` for RGB images: every output pixel
    /// samples the input at `(c·(in_w-1)/(out_w-1), r·(in_h-1)/(out_h-1))`, and channel values are
    /// truncated, not rounded.
    pub(crate) fn resize_rgb(src: &Planar, out_w: usize, out_h: usize) -> Planar {
        let mut out = Planar { width: out_w, height: out_h, channels: Default::default() };
        for channel in &mut out.channels {
            *channel = vec![0; out_w * out_h];
        }
        if out_w == 0 || out_h == 0 || src.width == 0 || src.height == 0 {
            return out;
        }
        let plan = ColumnPlan::new(src.width, out_w);
        let simd = plan.simd();
        let mut slots: [[Gathered; 2]; 3] = std::array::from_fn(|_| [Gathered::new(simd), Gathered::new(simd)]);
        let y_scale = (src.height as f64 - 1.0) / (out_h.max(2) as f64 - 1.0);
        let last_row = src.height - 1;
        let mut y = -y_scale;
        for r in 0..out_h {
            y += y_scale;
            let top = (y.floor().max(0.0) as usize).min(last_row);
            let bottom = (top + 1).min(last_row);
            let tb_frac = y - top as f64;
            let (tb, inv_tb) = (tb_frac as f32, (1.0 - tb_frac) as f32);
            for ((plane, out_plane), slots) in src.channels.iter().zip(&mut out.channels).zip(&mut slots) {
                let out_row = &mut out_plane[r * out_w..][..out_w];
                let (u, l) = fetch(slots, top, bottom, plane, src.width, &plan);
                let (upper, lower) = (&slots[u], &slots[l]);
                let (inv_frac, frac) = (&plan.inv_frac[..simd], &plan.frac[..simd]);
                let (ul, ur, ll, lr) =
                    (&upper.left[..simd], &upper.right[..simd], &lower.left[..simd], &lower.right[..simd]);
                for (i, o) in out_row[..simd].iter_mut().enumerate() {
                    // The corner weights as dlib forms them: vertical × horizontal, in `float`.
                    let (tl, tr) = (inv_tb * inv_frac[i], inv_tb * frac[i]);
                    let (bl, br) = (tb * inv_frac[i], tb * frac[i]);
                    *o = truncate_to_byte(tl * ul[i] + tr * ur[i] + bl * ll[i] + br * lr[i]);
                }
                let (upper_px, lower_px) =
                    (&plane[top * src.width..][..src.width], &plane[bottom * src.width..][..src.width]);
                let tail = plan.left.iter().zip(&plan.right).skip(simd).zip(&plan.tail);
                for (o, ((&li, &ri), &lr)) in out_row[simd..].iter_mut().zip(tail) {
                    let top_mix = (1.0 - lr) * f64::from(upper_px[li]) + lr * f64::from(upper_px[ri]);
                    let bottom_mix = (1.0 - lr) * f64::from(lower_px[li]) + lr * f64::from(lower_px[ri]);
                    *o = ((1.0 - tb_frac) * top_mix + tb_frac * bottom_mix) as u8;
                }
            }
        }
        out
    }
}

/// One level down dlib's `pyramid_down<6>`: `⌊5·size/6⌋` in each direction, bilinear.
pub(crate) fn pyramid_down6(src: &Planar) -> Planar {
    resize_rgb(src, src.width * 5 / 6, src.height * 5 / 6)
}

/// dlib's `pyramid_up(img, pyramid_down<2>)`: the output is as large as `pyramid_down<2>` maps
/// the input's rectangle up to, `(2w + 2) × (2h + 1)` pixels, filled by bilinear resizing.
pub(crate) fn pyramid_up2(src: &Planar) -> Planar {
    if src.width == 0 || src.height == 0 {
        return Planar::default();
    }
    let whole = FaceBox { left: 0, top: 0, right: src.width as i64 - 1, bottom: src.height as i64 - 1 };
    let up = round_rect(map_rect(whole, point_up2));
    resize_rgb(src, (up.right + 1) as usize, (up.bottom + 1) as usize)
}

/// The size of the image `pyramid_up2` makes from a `width × height` one (`None` if either
/// dimension would overflow).
pub(crate) fn pyramid_up2_size(width: usize, height: usize) -> Option<(usize, usize)> {
    if width == 0 || height == 0 {
        return Some((0, 0));
    }
    Some((width.checked_mul(2)?.checked_add(2)?, height.checked_mul(2)?.checked_add(1)?))
}

/// How many pyramid levels dlib's `create_fhog_pyramid` uses for an image: it shrinks the
/// image rectangle with `pyramid_down<6>::rect_down` (rounding each time) and counts the levels
/// until one is narrower or shorter than the minimum, that one included.
pub(crate) fn level_count(
    width: usize,
    height: usize,
    min_width: u64,
    min_height: u64,
    max_levels: u64,
) -> usize {
    let mut rect = FaceBox { left: 0, top: 0, right: width as i64 - 1, bottom: height as i64 - 1 };
    let mut levels = 0u64;
    let mut previous = (u64::MAX, u64::MAX);
    loop {
        rect = round_rect(map_rect(rect, point_down6));
        levels += 1;
        // dlib's `rectangle::width()` is unsigned: 0 for an empty rectangle.
        let (w, h) = if rect.is_empty() { (0, 0) } else { (rect.width() as u64, rect.height() as u64) };
        let (wide, tall) = (w >= min_width, h >= min_height);
        // With tiny minimum sizes dlib would go on to `max_levels` levels of empty images;
        // those find nothing, so stop at the first level of at most one pixel across, or one
        // that rounding no longer shrinks (a level equal to the last finds nothing new).
        if !(wide && tall && levels < max_levels) || w <= 1 || h <= 1 || (w, h) == previous {
            return levels as usize;
        }
        previous = (w, h);
    }
}

/// `pyramid_down<6>::point_down`: into the next smaller level.
fn point_down6((x, y): (f64, f64)) -> (f64, f64) {
    let ratio = 5.0 / 6.0;
    ((x - 0.3) * ratio, (y - 0.3) * ratio)
}

/// `pyramid_down<6>::point_up`: into the next larger level.
fn point_up6((x, y): (f64, f64)) -> (f64, f64) {
    let ratio = 6.0 / 5.0;
    (x * ratio + 0.3, y * ratio + 0.3)
}

/// `pyramid_down<2>::point_up`; note dlib's different x and y offsets.
fn point_up2((x, y): (f64, f64)) -> (f64, f64) {
    ((x + 1.25) * 2.0, (y + 0.75) * 2.0)
}

/// `pyramid_down<2>::point_down`.
fn point_down2((x, y): (f64, f64)) -> (f64, f64) {
    (x / 2.0 - 1.25, y / 2.0 - 0.75)
}

/// A rectangle with real corners (dlib's `drectangle`).
#[derive(Clone, Copy)]
struct DRect {
    tl: (f64, f64),
    br: (f64, f64),
}

fn map_rect(rect: FaceBox, map: impl Fn((f64, f64)) -> (f64, f64)) -> DRect {
    DRect { tl: map((rect.left as f64, rect.top as f64)), br: map((rect.right as f64, rect.bottom as f64)) }
}

fn map_levels(rect: FaceBox, levels: usize, map: fn((f64, f64)) -> (f64, f64)) -> FaceBox {
    let mut d = map_rect(rect, |p| p);
    for _ in 0..levels {
        d = DRect { tl: map(d.tl), br: map(d.br) };
    }
    round_rect(d)
}

/// dlib's `drectangle → rectangle` conversion: each corner coordinate `lround`ed.
fn round_rect(d: DRect) -> FaceBox {
    let round = |v: f64| v.round() as i64;
    FaceBox { left: round(d.tl.0), top: round(d.tl.1), right: round(d.br.0), bottom: round(d.br.1) }
}

/// `pyramid_down<6>::rect_up(rect, levels)`: from pyramid level `levels` to the image.
pub(crate) fn rect_up6(rect: FaceBox, levels: usize) -> FaceBox {
    map_levels(rect, levels, point_up6)
}

/// `pyramid_down<2>::rect_down(rect, levels)`: from an image upsampled `levels` times back to
/// the original.
pub(crate) fn rect_down2(rect: FaceBox, levels: usize) -> FaceBox {
    map_levels(rect, levels, point_down2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(width: usize, height: usize) -> Planar {
        let data: Vec<u8> = (0..width * height * 3).map(|i| (i * 7 % 251) as u8).collect();
        Planar::from_interleaved(width, height, &data)
    }

    #[test]
    fn pyramid_sizes_follow_dlib() {
        let img = ramp(640, 480);
        let down = pyramid_down6(&img);
        assert_eq!((down.width, down.height), (533, 400));
        let up = pyramid_up2(&ramp(3, 2));
        assert_eq!((up.width, up.height), (8, 5));
        assert_eq!(pyramid_up2_size(3, 2), Some((8, 5)));
        assert_eq!(level_count(640, 480, 64, 64, 1000), 12);
        assert_eq!(level_count(0, 0, 64, 64, 1000), 1);
        // Without minimum sizes the count still ends, once levels stop shrinking.
        assert!((12..=64).contains(&level_count(640, 480, 0, 0, u64::MAX)));
    }

    #[test]
    fn byte_truncation_matches_the_cast() {
        for i in 0..=65536 {
            let v = i as f32 * (255.999 / 65536.0);
            assert_eq!(truncate_to_byte(v), v as i32 as u8, "{v}");
        }
        for v in [0.0, 0.5, 1.0, 1.5, 2.5, 254.99998, 255.0, 255.5] {
            assert_eq!(truncate_to_byte(v), v as i32 as u8, "{v}");
        }
    }

    #[test]
    fn resizing_to_the_same_size_copies() {
        let img = ramp(37, 5);
        let same = resize_rgb(&img, 37, 5);
        assert_eq!(same.channels, img.channels);
    }

    #[test]
    fn degenerate_resizes_do_not_panic() {
        for (w, h) in [(1, 1), (1, 7), (9, 1), (2, 2)] {
            let img = ramp(w, h);
            for (ow, oh) in [(0, 0), (1, 1), (5, 3), (20, 1), (1, 20)] {
                let out = resize_rgb(&img, ow, oh);
                assert!(out.channels.iter().all(|c| c.len() == ow * oh));
            }
            let _ = pyramid_up2(&img);
            let _ = pyramid_down6(&img);
        }
    }

    #[test]
    fn rect_maps_round_trip_roughly() {
        let r = FaceBox { left: 100, top: 50, right: 180, bottom: 130 };
        let up = rect_up6(r, 2);
        assert_eq!(up, FaceBox { left: 145, top: 73, right: 260, bottom: 188 });
        let down = rect_down2(FaceBox { left: 203, top: 103, right: 363, bottom: 263 }, 1);
        assert_eq!(down, FaceBox { left: 100, top: 51, right: 180, bottom: 131 });
    }
}
