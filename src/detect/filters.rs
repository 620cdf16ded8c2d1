//! Sliding the detectors' filters over a level's fHOG planes to get their score ("saliency")
//! images, with the float summation order of dlib's `float_spatially_filter_image_separable`
//! and `spatially_filter_image`, so scores match dlib's bit for bit.
//!
//! dlib sums each output in three interleaved partial sums (taps 0,3,6,…; 1,4,7,…; 2,5,8,…)
//! for columns its 8-wide SIMD loop covers, and in one running sum for the columns after it.
//! Each pass here is a plain loop over outputs that are contiguous in memory, so the compiler
//! vectorises it across outputs: the row pass reads a plane stored 4 rows interleaved, and
//! writes (like the column pass) column by column.

use super::fhog::{Fhog, PLANES};
use super::simd::avx2_dispatch;
use super::svd::SeparablePair;

/// One separable term of a filter bank: a row filter and a column filter on one plane.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Term {
    pub plane: usize,
    row: Vec<f32>,
    col: Vec<f32>,
}

impl Term {
    pub(crate) fn new(plane: usize, pair: &SeparablePair) -> Self {
        Self { plane, row: pair.row.clone(), col: pair.col.clone() }
    }
}

/// One detector's filters over the 31 planes, in the form dlib would apply them.
#[derive(Clone, Debug)]
pub(crate) enum FilterBank {
    /// Terms in dlib's order (planes ascending, singular values descending).
    Separable { terms: Vec<Term> },
    /// One full `rows × cols` filter per plane, row-major.
    Full { rows: usize, cols: usize, filters: Vec<Vec<f32>> },
}

/// The inclusive range of saliency positions a filter fully covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Area {
    pub top: usize,
    pub left: usize,
    pub bottom: usize,
    pub right: usize,
}

impl Area {
    fn cols(&self) -> usize {
        self.right - self.left + 1
    }
}

/// The valid output range for a `rows × cols` filter on a `nr × nc` image (dlib's
/// `non_border`), `None` when empty.
fn valid_area(nr: usize, nc: usize, rows: usize, cols: usize) -> Option<Area> {
    let (top, left) = (rows / 2, cols / 2);
    let end_row = nr.checked_sub((rows - 1) / 2)?;
    let end_col = nc.checked_sub((cols - 1) / 2)?;
    (end_row > top && end_col > left).then(|| Area { top, left, bottom: end_row - 1, right: end_col - 1 })
}

/// Columns of `area` that dlib's 8-wide SIMD loop covers (it runs while 8 columns fit).
fn simd_cols(area: Area) -> usize {
    area.cols() / 8 * 8
}

/// One detector's scores over a level: `None` where no position is valid (tiny level, or no
/// filters), else the valid area and its values, stored column by column, `stride` values
/// per column (the rows past the area's are scratch space of the column pass).
#[derive(Clone, Debug, Default)]
pub(crate) struct Saliency {
    pub area: Option<Area>,
    stride: usize,
    values: Vec<f32>,
}

impl Saliency {
    /// The score at level position `(r, c)`, which must lie in the area.
    pub(crate) fn at(&self, area: Area, r: usize, c: usize) -> f32 {
        self.values[(c - area.left) * self.stride + r - area.top]
    }

    /// Sizes the values for `area`; they need no clearing, as the first filter writes them all.
    fn reset(&mut self, area: Option<Area>, stride: usize) {
        self.area = area;
        self.stride = stride;
        self.values.resize(area.map_or(0, |a| a.cols() * stride), 0.0);
    }
}

/// Reusable buffers for `saliencies`.
#[derive(Default)]
pub(crate) struct Scratch {
    /// The current plane, 4 rows interleaved: `quads[(group · nc + c) · 4 + j]` is row
    /// `4·group + j`, column `c`.
    quads: Vec<f32>,
    /// Whether each row group of `quads` is all zeros (the padding, or a blank image part).
    zero_groups: Vec<bool>,
    /// One row group's row pass output, `[column][j]`.
    group_out: Vec<f32>,
    /// The row pass output for the whole plane, column by column (`nr` rows each).
    columns: Vec<f32>,
}

/// Every detector's score at every valid position of `feats` into `outs`. Planes are visited
/// in order and each is shared by all the detectors' terms on it; each detector still adds
/// its terms in its own order, as dlib does.
pub(crate) fn saliencies(banks: &[&FilterBank], feats: &Fhog, outs: &mut [Saliency], scratch: &mut Scratch) {
    let (nr, nc) = (feats.rows, feats.cols);
    for (bank, out) in banks.iter().zip(outs.iter_mut()) {
        let area = match bank {
            FilterBank::Separable { terms } => {
                terms.first().and_then(|t| valid_area(nr, nc, t.col.len(), t.row.len()))
            }
            FilterBank::Full { rows, cols, .. } => valid_area(nr, nc, *rows, *cols),
        };
        out.reset(area, nr);
    }
    let mut done = vec![0usize; banks.len()];
    for plane in 0..PLANES {
        let mut interleaved = false;
        for (d, bank) in banks.iter().enumerate() {
            let FilterBank::Separable { terms } = bank else { continue };
            let Some(area) = outs[d].area else { continue };
            while let Some(term) = terms.get(done[d]).filter(|t| t.plane == plane) {
                if !interleaved {
                    interleave_rows(feats.plane(plane), nr, nc, scratch);
                    interleaved = true;
                }
                separable(nr, nc, area, term, &mut outs[d].values, scratch, done[d] > 0);
                done[d] += 1;
            }
        }
    }
    for (bank, out) in banks.iter().zip(outs.iter_mut()) {
        if let (FilterBank::Full { rows, cols, filters }, Some(area)) = (bank, out.area) {
            for (plane, filter) in filters.iter().enumerate().take(PLANES) {
                full(feats, plane, filter, *rows, *cols, area, &mut out.values, plane > 0);
            }
        }
    }
}

avx2_dispatch! {
    /// Copies a plane into `scratch.quads`, 4 rows interleaved (rows past the end are zeros), and
    /// notes which row groups are all zeros.
    fn interleave_rows(plane: &[f32], nr: usize, nc: usize, scratch: &mut Scratch) {
        let groups = nr.div_ceil(4);
        scratch.quads.clear();
        scratch.quads.resize(groups * nc * 4, 0.0);
        scratch.zero_groups.clear();
        for (group, dst) in scratch.quads.chunks_exact_mut(nc * 4).enumerate() {
            let mut zero = true;
            for j in 0..4.min(nr - group * 4) {
                for (quad, &v) in dst.chunks_exact_mut(4).zip(&plane[(group * 4 + j) * nc..][..nc]) {
                    quad[j] = v;
                    zero &= v == 0.0;
                }
            }
            scratch.zero_groups.push(zero);
        }
    }
}

/// Writes or adds `value` (every filter after the first adds).
#[inline(always)]
fn put(out: &mut f32, value: f32, accumulate: bool) {
    if accumulate {
        *out += value;
    } else {
        *out = value;
    }
}

/// `out[i] (+)= Σ_n input[i + STRIDE·n] · taps[n]` for every `i`, in dlib's three interleaved
/// partial sums or (not `interleaved`) its one running sum. dlib starts each sum at 0;
/// starting at the first product differs only in the sign of a zero sum, which no comparison
/// or score can see.
#[inline(always)]
fn correlate<const STRIDE: usize>(
    input: &[f32],
    taps: &[f32],
    out: &mut [f32],
    interleaved: bool,
    accumulate: bool,
) {
    if let Ok(taps) = <&[f32; 10]>::try_from(taps) {
        correlate10::<STRIDE>(input, taps, out, interleaved, accumulate);
        return;
    }
    let input = &input[..out.len() + (taps.len() - 1) * STRIDE];
    for (i, o) in out.iter_mut().enumerate() {
        let p = |n: usize| input[i + n * STRIDE] * taps[n];
        let value = if !interleaved || taps.len() < 3 {
            // With fewer than three taps dlib's interleaved loop does not run either.
            (1..taps.len()).fold(p(0), |s, n| s + p(n))
        } else {
            let (mut s0, mut s1, mut s2) = (p(0), p(1), p(2));
            let mut n = 3;
            while n + 2 < taps.len() {
                (s0, s1, s2) = (s0 + p(n), s1 + p(n + 1), s2 + p(n + 2));
                n += 3;
            }
            (n..taps.len()).fold(s0, |s, m| s + p(m)) + (s1 + s2)
        };
        put(o, value, accumulate);
    }
}

/// `correlate` for the frontal detector's 10-tap filters, written out so it vectorises.
#[inline(always)]
fn correlate10<const STRIDE: usize>(
    input: &[f32],
    t: &[f32; 10],
    out: &mut [f32],
    interleaved: bool,
    accumulate: bool,
) {
    let input = &input[..out.len() + 9 * STRIDE];
    if interleaved {
        for (i, o) in out.iter_mut().enumerate() {
            let p = |n: usize| input[i + n * STRIDE] * t[n];
            let s0 = p(0) + p(3) + p(6) + p(9);
            let s1 = p(1) + p(4) + p(7);
            let s2 = p(2) + p(5) + p(8);
            put(o, s0 + (s1 + s2), accumulate);
        }
    } else {
        for (i, o) in out.iter_mut().enumerate() {
            let p = |n: usize| input[i + n * STRIDE] * t[n];
            let s = p(0) + p(1) + p(2) + p(3) + p(4) + p(5) + p(6) + p(7) + p(8) + p(9);
            put(o, s, accumulate);
        }
    }
}

/// `correlate` with its two flags as constants, so each loop is compiled without branches.
#[inline(always)]
fn correlate_with<const STRIDE: usize>(
    input: &[f32],
    taps: &[f32],
    out: &mut [f32],
    interleaved: bool,
    accumulate: bool,
) {
    match (interleaved, accumulate) {
        (true, true) => correlate::<STRIDE>(input, taps, out, true, true),
        (true, false) => correlate::<STRIDE>(input, taps, out, true, false),
        (false, true) => correlate::<STRIDE>(input, taps, out, false, true),
        (false, false) => correlate::<STRIDE>(input, taps, out, false, false),
    }
}

avx2_dispatch! {
    /// One separable term on the plane in `scratch.quads`: the row pass over every row group
    /// (4 rows at once), stored column by column, then the column pass over the valid area.
    fn separable(
        nr: usize,
        nc: usize,
        area: Area,
        term: &Term,
        out: &mut [f32],
        scratch: &mut Scratch,
        accumulate: bool,
    ) {
        let (vc, split) = (area.cols(), simd_cols(area));
        let Scratch { quads, zero_groups, group_out, columns } = scratch;
        // Slack: the last column's scratch rows (and the last row group's) run a few values past.
        columns.resize(vc * nr + term.col.len().max(4), 0.0);
        group_out.resize(vc * 4, 0.0);
        // Columns are `nr` rows apart, so the last row group's quads spill into the next column's
        // first rows; going down from the last group, the first group then overwrites them.
        for (group, &zero) in zero_groups.iter().enumerate().rev() {
            if zero {
                for c in 0..vc {
                    columns[c * nr + group * 4..][..4].fill(0.0);
                }
                continue;
            }
            // Output column first_col + c reads input columns c.. (4 values per column).
            let input = &quads[group * nc * 4..][..nc * 4];
            let (simd, tail) = group_out.split_at_mut(split * 4);
            correlate_with::<4>(input, &term.row, simd, true, false);
            correlate_with::<4>(&input[split * 4..], &term.row, tail, false, false);
            for (c, quad) in group_out.chunks_exact(4).enumerate() {
                columns[c * nr + group * 4..][..4].copy_from_slice(quad);
            }
        }
        // All columns in one sweep, each column's scratch rows included (reading into the next
        // column): two long loops rather than one short one per column.
        let (simd, tail) = out[..vc * nr].split_at_mut(split * nr);
        correlate_with::<1>(columns, &term.col, simd, true, accumulate);
        correlate_with::<1>(&columns[split * nr..], &term.col, tail, false, accumulate);
    }
}

/// One full filter (dlib's `float_spatially_filter_image`): the interleaved sums run across
/// each filter row and carry over from row to row.
#[allow(clippy::too_many_arguments)]
fn full(
    feats: &Fhog,
    plane: usize,
    filter: &[f32],
    rows: usize,
    cols: usize,
    area: Area,
    out: &mut [f32],
    accumulate: bool,
) {
    let nc = feats.cols;
    let input = feats.plane(plane);
    let split = area.left + simd_cols(area);
    for r in area.top..=area.bottom {
        for c in area.left..=area.right {
            let at = |m: usize, n: usize| input[(r - area.top + m) * nc + c - area.left + n];
            let value = if c < split {
                let mut sums = [0.0f32; 3];
                for m in 0..rows {
                    let taps = &filter[m * cols..][..cols];
                    let mut n = 0;
                    while n + 2 < cols {
                        for (k, sum) in sums.iter_mut().enumerate() {
                            *sum += at(m, n + k) * taps[n + k];
                        }
                        n += 3;
                    }
                    for (i, &tap) in taps.iter().enumerate().skip(n) {
                        sums[0] += at(m, i) * tap;
                    }
                }
                sums[0] + (sums[1] + sums[2])
            } else {
                let mut sum = 0.0f32;
                for m in 0..rows {
                    for (n, &tap) in filter[m * cols..][..cols].iter().enumerate() {
                        sum += at(m, n) * tap;
                    }
                }
                sum
            };
            put(&mut out[(c - area.left) * feats.rows + r - area.top], value, accumulate);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feats(rows: usize, cols: usize) -> Fhog {
        let planes = (0..PLANES * rows * cols).map(|i| ((i * 13) % 29) as f32 / 29.0).collect();
        Fhog { rows, cols, planes }
    }

    fn bank_pair(taps: usize) -> (FilterBank, FilterBank) {
        let row: Vec<f32> = (0..taps).map(|i| (i as f32 - 4.5) / 7.0).collect();
        let col: Vec<f32> = (0..taps).map(|i| 1.0 / (1.0 + i as f32)).collect();
        let sep = FilterBank::Separable {
            terms: vec![Term::new(3, &SeparablePair { row: row.clone(), col: col.clone() })],
        };
        let mut filters = vec![vec![0.0f32; taps * taps]; PLANES];
        for r in 0..taps {
            for c in 0..taps {
                filters[3][r * taps + c] = col[r] * row[c];
            }
        }
        (sep, FilterBank::Full { rows: taps, cols: taps, filters })
    }

    #[test]
    fn separable_and_full_filters_agree() {
        for (taps, rows, cols) in [(10, 14, 23), (10, 27, 40), (7, 12, 30)] {
            let f = feats(rows, cols);
            let (sep, full) = bank_pair(taps);
            let mut outs = vec![Saliency::default(), Saliency::default()];
            saliencies(&[&sep, &full], &f, &mut outs, &mut Scratch::default());
            let area = outs[0].area.unwrap();
            assert_eq!(outs[1].area, Some(area));
            assert_eq!(area.cols(), cols - taps + 1);
            for r in area.top..=area.bottom {
                for c in area.left..=area.right {
                    let (a, b) = (outs[0].at(area, r, c), outs[1].at(area, r, c));
                    assert!((a - b).abs() < 1e-5, "{a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn small_levels_have_no_area() {
        let pair = SeparablePair { row: vec![1.0; 10], col: vec![1.0; 10] };
        let bank = FilterBank::Separable { terms: vec![Term::new(0, &pair)] };
        let (mut outs, mut s) = (vec![Saliency::default()], Scratch::default());
        saliencies(&[&bank], &feats(9, 40), &mut outs, &mut s);
        assert_eq!(outs[0].area, None);
        saliencies(&[&bank], &Fhog::default(), &mut outs, &mut s);
        assert_eq!(outs[0].area, None);
        saliencies(&[&bank], &feats(10, 10), &mut outs, &mut s);
        assert_eq!(outs[0].area, Some(Area { top: 5, left: 5, bottom: 5, right: 5 }));
    }
}
