//! Felzenszwalb's 31-feature HOG ("fHOG") of an RGB image, computed as dlib's
//! `extract_fhog_features` does, bit for bit: per-pixel gradients of the strongest colour
//! channel, 18 orientation bins with bilinear voting into cells, block normalisation, and
//! 18 signed + 9 unsigned + 4 texture features per cell, in planes padded for filtering.

use super::pyramid::Planar;
use super::simd::avx2_dispatch;

/// Number of feature planes.
pub(crate) const PLANES: usize = 31;

/// dlib's unit vectors for the 9 unsigned orientations (as `float`).
const DIRECTIONS: [(f32, f32); 9] = [
    (1.0000, 0.0000),
    (0.9397, 0.3420),
    (0.7660, 0.6428),
    (0.500, 0.8660),
    (0.1736, 0.9848),
    (-0.1736, 0.9848),
    (-0.5000, 0.8660),
    (-0.7660, 0.6428),
    (-0.9397, 0.3420),
];

/// 31 feature planes of `rows × cols` cells each, plane-major. The image's cells sit at an
/// offset of `((filter_rows-1)/2, (filter_cols-1)/2)` inside a zero border, so a filter of that
/// size can slide over every position (dlib's `filter_rows_padding`).
#[derive(Clone, Default)]
pub(crate) struct Fhog {
    pub rows: usize,
    pub cols: usize,
    pub planes: Vec<f32>,
}

impl Fhog {
    /// Plane `index`, row-major.
    pub(crate) fn plane(&self, index: usize) -> &[f32] {
        &self.planes[index * self.rows * self.cols..][..self.rows * self.cols]
    }
}

/// The cells' 18-bin orientation histograms, with a one-cell border all round.
struct Histograms {
    cols: usize,
    bins: Vec<[f32; 18]>,
}

avx2_dispatch! {
    /// The fHOG of `img` with `cell_size`-pixel cells (dlib's `extract_fhog_features` into planar
    /// `array2d<float>`s). Images too small for one interior cell give empty planes.
    pub(crate) fn extract(img: &Planar, cell_size: usize, filter_rows: usize, filter_cols: usize) -> Fhog {
        let cells_of = |n: usize| ((n as f32 / cell_size as f32) as f64 + 0.5) as usize;
        let (cells_nr, cells_nc) = (cells_of(img.height), cells_of(img.width));
        if cells_nr < 3 || cells_nc < 3 {
            return Fhog::default();
        }
        let hist = histograms(img, cell_size, cells_nr, cells_nc);
        let energy = cell_energy(&hist, cells_nr, cells_nc);
        let blocks = BlockNorms::new(&energy, cells_nr, cells_nc);
        let (hog_nr, hog_nc) = (cells_nr - 2, cells_nc - 2);
        let rows = hog_nr + filter_rows - 1;
        let cols = hog_nc + filter_cols - 1;
        let mut out = Fhog { rows, cols, planes: vec![0.0; PLANES * rows * cols] };
        let (row_offset, col_offset) = ((filter_rows - 1) / 2, (filter_cols - 1) / 2);
        for y in 0..hog_nr {
            for x in 0..hog_nc {
                let features = cell_features(&hist.bins[(y + 2) * hist.cols + x + 2], &blocks, y, x);
                let at = (y + row_offset) * cols + x + col_offset;
                for (plane, value) in features.into_iter().enumerate() {
                    out.planes[plane * rows * cols + at] = value;
                }
            }
        }
        out
    }
}

/// Per-pixel gradient orientation keys and magnitudes of one image row.
struct RowGradients {
    keys: Vec<u32>,
    mags: Vec<f32>,
}

/// The nearest of 18 signed orientations (dlib's `best_o`): 0–8 along `DIRECTIONS`, 9–17
/// against them; 0 for a zero gradient. Float products and ties as in dlib: the first
/// direction whose dot product (or its negation) beats the best so far wins.
fn orientation(dx: f32, dy: f32) -> u32 {
    let mut best_dot = 0.0f32;
    let mut best = 0;
    for (o, &(ux, uy)) in (0u32..).zip(&DIRECTIONS) {
        let dot = dx * ux + dy * uy;
        if dot > best_dot {
            (best_dot, best) = (dot, o);
        } else if -dot > best_dot {
            (best_dot, best) = (-dot, o + 9);
        }
    }
    best
}

/// Gradients of row `y` for columns `xs`, into `keys` (see `orientation_key`) and `mags` (one
/// per column): of the colour channel with the largest squared length (in `f32`, exact for
/// 8-bit differences). dlib's SIMD columns prefer the later channel on a tie, its scalar ones
/// the earlier.
#[inline(always)]
fn row_gradients(
    img: &Planar,
    y: usize,
    xs: std::ops::Range<usize>,
    later_wins_ties: bool,
    keys: &mut [u32],
    mags: &mut [f32],
) {
    let w = img.width;
    let n = xs.len();
    let rows = img.channels.each_ref().map(|plane| {
        let here = &plane[y * w..][..w];
        let left = &here[xs.start - 1..][..n];
        let right = &here[xs.start + 1..][..n];
        (left, right, &plane[(y - 1) * w + xs.start..][..n], &plane[(y + 1) * w + xs.start..][..n])
    });
    let grad = |ch: usize, i: usize| {
        let (left, right, up, down) = rows[ch];
        let dx = f32::from(i16::from(right[i]) - i16::from(left[i]));
        let dy = f32::from(i16::from(down[i]) - i16::from(up[i]));
        (dx, dy, dx * dx + dy * dy)
    };
    for (i, (key, mag)) in keys[..n].iter_mut().zip(&mut mags[..n]).enumerate() {
        let (mut dx, mut dy, mut len) = grad(0, i);
        for ch in 1..3 {
            let (cx, cy, clen) = grad(ch, i);
            let wins = if later_wins_ties { clen >= len } else { clen > len };
            dx = if wins { cx } else { dx };
            dy = if wins { cy } else { dy };
            len = if wins { clen } else { len };
        }
        *key = orientation_key(dx, dy);
        *mag = len.sqrt();
    }
}

/// Gradients are looked up in a table of orientations: `TABLE_SIDE` columns (`dx` from −255)
/// per row of `dy` (from −255).
const TABLE_SIDE: u32 = 511;

/// A gradient's position in the orientation table, computed in `f32` (all values are exact
/// integers) so the row loop vectorises.
#[inline(always)]
fn orientation_key(dx: f32, dy: f32) -> u32 {
    let index = (dy + 255.0) * TABLE_SIDE as f32 + (dx + 255.0);
    // Adding 2²³ puts the (integer, < 2²³) index in the mantissa bits.
    (index + 8_388_608.0).to_bits() & 0x7F_FFFF
}

/// dlib's orientation bin of every gradient an 8-bit image can have, computed once (255 KiB):
/// a lookup is much cheaper than 9 dot products per pixel.
pub(crate) fn orientation_table() -> &'static [u8] {
    static TABLE: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        (0..TABLE_SIDE * TABLE_SIDE)
            .map(|i| {
                let (dy, dx) = ((i / TABLE_SIDE) as f32 - 255.0, (i % TABLE_SIDE) as f32 - 255.0);
                orientation(dx, dy) as u8
            })
            .collect()
    })
}

/// Where each pixel column votes: the left cell column (in `hist`, which has a border) as an
/// offset in `f32`s, and the two horizontal weights. dlib's SIMD loop multiplies them by the
/// magnitude first, its scalar tail by the vertical weight first.
struct ColumnVotes {
    offset: Vec<u32>,
    left: Vec<f32>,
    right: Vec<f32>,
}

#[inline(always)]
fn column_votes(cell_size: usize, visible_nc: usize, simd_end: usize) -> ColumnVotes {
    let cell = cell_size as f32;
    let mut votes = ColumnVotes { offset: vec![], left: vec![], right: vec![] };
    for x in 1..visible_nc {
        let (col, left, right) = if x < simd_end {
            let xp = (x as f32 + 0.5) / cell + 0.5;
            let ixp = xp as i32 as f32;
            let vx0 = xp - ixp;
            (ixp as usize, 1.0 - vx0, vx0)
        } else {
            let xp = ((x as f64 + 0.5) / f64::from(cell) - 0.5) as f32;
            let ixp = xp.floor();
            let vx0 = xp - ixp;
            ((ixp as i64 + 1) as usize, (1.0 - f64::from(vx0)) as f32, vx0)
        };
        votes.offset.push((col * 18) as u32);
        votes.left.push(left);
        votes.right.push(right);
    }
    votes
}

/// Every pixel's gradient magnitude voted into the four nearest cells' histograms, in the
/// row-major pixel order dlib uses (float sums depend on the order).
#[inline(always)]
fn histograms(img: &Planar, cell_size: usize, cells_nr: usize, cells_nc: usize) -> Histograms {
    let mut hist = Histograms { cols: cells_nc + 2, bins: vec![[0.0; 18]; (cells_nr + 2) * (cells_nc + 2)] };
    let visible_nr = (cells_nr * cell_size).min(img.height) - 1;
    let visible_nc = (cells_nc * cell_size).min(img.width) - 1;
    // dlib handles columns 8 at a time while a whole group fits before `visible_nc`, then
    // one at a time; the two paths break ties and round the votes differently.
    let simd_end = 1 + (visible_nc - 1) / 8 * 8;
    let split = simd_end - 1;
    let columns = column_votes(cell_size, visible_nc, simd_end);
    let n = visible_nc - 1;
    let mut grads = RowGradients { keys: vec![0; n], mags: vec![0.0; n] };
    let table = orientation_table();
    let stride = hist.cols * 18;
    for y in 1..visible_nr {
        let yp = ((y as f64 + 0.5) / cell_size as f64 - 0.5) as f32;
        let iyp = yp.floor();
        let vy0 = yp - iyp;
        let vy1 = (1.0 - f64::from(vy0)) as f32;
        let (keys, mags) = (&mut grads.keys, &mut grads.mags);
        row_gradients(img, y, 1..simd_end, true, &mut keys[..split], &mut mags[..split]);
        row_gradients(img, y, simd_end..visible_nc, false, &mut keys[split..], &mut mags[split..]);
        // Row index of the upper cell in `hist`, which has a one-cell border.
        let row = (iyp as i64 + 1) as usize;
        let (upper, lower) = hist.bins.as_flattened_mut()[row * stride..][..2 * stride].split_at_mut(stride);
        // One pixel's four bilinear votes: upper-left, lower-left, upper-right, lower-right.
        let mut vote = |i: usize, amounts: [f32; 4]| {
            // Offsets are below `stride − 18` by construction; saying so drops the bounds checks.
            let bin = u32::from(table[grads.keys[i] as usize]);
            let at = ((columns.offset[i] + bin) as usize).min(stride - 19);
            upper[at] += amounts[0];
            lower[at] += amounts[1];
            upper[at + 18] += amounts[2];
            lower[at + 18] += amounts[3];
        };
        let (left, right, mags) = (&columns.left[..n], &columns.right[..n], &grads.mags[..n]);
        for i in 0..split {
            let (l, r) = (left[i] * mags[i], right[i] * mags[i]);
            vote(i, [vy1 * l, vy0 * l, vy1 * r, vy0 * r]);
        }
        for i in split..n {
            let (l, r, v) = (left[i], right[i], mags[i]);
            vote(i, [vy1 * l * v, vy0 * l * v, vy1 * r * v, vy0 * r * v]);
        }
    }
    hist
}

/// Each cell's energy: the sum over the 9 unsigned orientations of the squared bin sums.
#[inline(always)]
fn cell_energy(hist: &Histograms, cells_nr: usize, cells_nc: usize) -> Vec<f32> {
    let mut energy = vec![0.0f32; cells_nr * cells_nc];
    for r in 0..cells_nr {
        for c in 0..cells_nc {
            let h = &hist.bins[(r + 1) * hist.cols + c + 1];
            let e = &mut energy[r * cells_nc + c];
            for o in 0..9 {
                let s = h[o] + h[o + 9];
                *e += s * s;
            }
        }
    }
    energy
}

/// For every 2×2 block of cells (by its top-left cell): the clipping level `0.2·√(E + ε)`
/// and the normaliser `0.1 / that`, as dlib's 4-lane code computes them.
struct BlockNorms {
    cols: usize,
    clip: Vec<f32>,
    scale: Vec<f32>,
}

impl BlockNorms {
    #[inline(always)]
    fn new(energy: &[f32], cells_nr: usize, cells_nc: usize) -> Self {
        let eps = 0.0001f32;
        let (rows, cols) = (cells_nr - 1, cells_nc - 1);
        let mut clip = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                let e = |rr: usize, cc: usize| energy[rr * cells_nc + cc];
                let sum = e(r, c) + e(r, c + 1) + e(r + 1, c) + e(r + 1, c + 1) + eps;
                clip.push(0.2f32 * sum.sqrt());
            }
        }
        let scale = clip.iter().map(|&nn| 0.1f32 / nn).collect();
        Self { cols, clip, scale }
    }

    /// The four blocks containing interior cell `(y+1, x+1)`, in dlib's lane order.
    #[inline(always)]
    fn around(&self, y: usize, x: usize) -> [(f32, f32); 4] {
        [(y + 1, x + 1), (y, x + 1), (y + 1, x), (y, x)].map(|(r, c)| {
            let i = r * self.cols + c;
            (self.clip[i], self.scale[i])
        })
    }
}

/// The 31 features of interior cell `(y+1, x+1)` with histogram `h`: each bin clipped and
/// normalised by its four blocks and summed (dlib's `sum` of a 4-lane vector: pairs first).
#[inline(always)]
fn cell_features(h: &[f32; 18], blocks: &BlockNorms, y: usize, x: usize) -> [f32; PLANES] {
    let lanes = blocks.around(y, x);
    let norm = |value: f32| -> [f32; 4] {
        lanes.map(|(clip, scale)| {
            let clipped = if value < clip { value } else { clip };
            clipped * scale
        })
    };
    let lane_sum = |v: [f32; 4]| (v[0] + v[1]) + (v[2] + v[3]);
    let mut out = [0.0f32; PLANES];
    let mut texture = [0.0f32; 4];
    for o in (0..18).step_by(3) {
        let [h0, h1, h2] = [norm(h[o]), norm(h[o + 1]), norm(h[o + 2])];
        out[o] = lane_sum(h0);
        out[o + 1] = lane_sum(h1);
        out[o + 2] = lane_sum(h2);
        for k in 0..4 {
            texture[k] += h0[k] + h1[k] + h2[k];
        }
    }
    for o in 0..9 {
        out[18 + o] = lane_sum(norm(h[o] + h[o + 9]));
    }
    let texture_scale = (2.0 * 0.2357f64) as f32;
    for k in 0..4 {
        out[27 + k] = texture[k] * texture_scale;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_images_have_no_cells() {
        for (w, h) in [(0, 0), (1, 1), (19, 100), (100, 19), (3, 3)] {
            let data = vec![128u8; w * h * 3];
            let f = extract(&Planar::from_interleaved(w, h, &data), 8, 10, 10);
            assert_eq!((f.rows, f.cols), (0, 0));
        }
    }

    #[test]
    fn planes_are_padded_around_the_cells() {
        let (w, h) = (64, 48);
        let data: Vec<u8> = (0..w * h * 3).map(|i| ((i / 3) % w * 4) as u8).collect();
        let f = extract(&Planar::from_interleaved(w, h, &data), 8, 10, 10);
        // 8 × 6 cells, 6 × 4 interior, plus 9 of padding.
        assert_eq!((f.rows, f.cols), (13, 15));
        let plane = f.plane(0);
        assert!(plane[..4 * 15].iter().all(|&v| v == 0.0));
        // A horizontal ramp has gradient along +x: orientation 0 is strongly present.
        assert!(plane[4 * 15 + 4] > 0.1);
        assert!(f.planes.iter().all(|v| v.is_finite() && *v >= 0.0));
    }

    #[test]
    fn the_table_holds_every_orientation() {
        let table = orientation_table();
        for dy in -255i16..=255 {
            for dx in -255i16..=255 {
                let (x, y) = (f32::from(dx), f32::from(dy));
                assert_eq!(u32::from(table[orientation_key(x, y) as usize]), orientation(x, y), "{dx},{dy}");
            }
        }
    }

    #[test]
    fn orientation_bins_follow_the_gradient_direction() {
        assert_eq!(orientation(0.0, 0.0), 0);
        assert_eq!(orientation(5.0, 0.0), 0);
        assert_eq!(orientation(-5.0, 0.0), 9);
        assert_eq!(orientation(0.0, 5.0), 4);
        assert_eq!(orientation(0.0, -5.0), 13);
    }
}
