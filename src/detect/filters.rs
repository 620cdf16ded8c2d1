//! Sliding the detectors' filters over a level's fHOG planes to get their score ("saliency")
//! images, with the float summation order of dlib's `float_spatially_filter_image_separable`
//! and `spatially_filter_image`, so scores match dlib's bit for bit.
//!
//! dlib sums each output in three interleaved partial sums (taps 0,3,6,…; 1,4,7,…; 2,5,8,…)
//! for columns its 8-wide SIMD loop covers, and in one running sum for the columns after it.
//! Each pass here computes 4 outputs at once across the direction it does not filter: the
//! row pass 4 rows (reading a plane stored 4 rows interleaved), the column pass 4 columns, so
//! every load is one whole group of 4 values.

use super::fhog::{Fhog, PLANES};
use super::svd::SeparablePair;

/// Four lanes: the unit of every load, multiply and add of the kernels (one SSE register).
type Quad = [f32; 4];

#[inline(always)]
fn mul(a: Quad, b: Quad) -> Quad {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3]]
}

#[inline(always)]
fn add(a: Quad, b: Quad) -> Quad {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

/// One separable term of a filter bank: a row filter and a column filter on one plane, each
/// tap repeated across a quad.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Term {
    pub plane: usize,
    row: Vec<Quad>,
    col: Vec<Quad>,
}

impl Term {
    pub(crate) fn new(plane: usize, pair: &SeparablePair) -> Self {
        let splat = |taps: &[f32]| taps.iter().map(|&t| [t; 4]).collect();
        Self { plane, row: splat(&pair.row), col: splat(&pair.col) }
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

/// The valid output range for a `rows × cols` filter on a `nr × nc` image (dlib's
/// `non_border`), `None` when empty.
fn valid_area(nr: usize, nc: usize, rows: usize, cols: usize) -> Option<Area> {
    let (top, left) = (rows / 2, cols / 2);
    let end_row = nr.checked_sub((rows - 1) / 2)?;
    let end_col = nc.checked_sub((cols - 1) / 2)?;
    (end_row > top && end_col > left).then(|| Area { top, left, bottom: end_row - 1, right: end_col - 1 })
}

/// First column past dlib's SIMD loop over `[start, end)`: it runs while 8 columns fit.
fn simd_end(start: usize, end: usize) -> usize {
    start + (end - start) / 8 * 8
}

/// Writes `value` into the saliency image, or adds it (every filter after the first).
fn store(out: &mut f32, value: f32, accumulate: bool) {
    if accumulate {
        *out += value;
    } else {
        *out = value;
    }
}

/// Reusable buffers for `saliencies`.
#[derive(Default)]
pub(crate) struct Scratch {
    /// The current plane, 4 rows interleaved: `quads[group · nc + c][j]` is row `4·group + j`.
    quads: Vec<Quad>,
    /// Whether each row group of `quads` is all zeros (the padding, or a blank image part).
    zero_groups: Vec<bool>,
    /// The row pass output in blocks of 4 columns: `[block · nr4 + row][i]` is column
    /// `first_col + 4·block + i`.
    rows_filtered: Vec<Quad>,
}

/// Every detector's score at every position of `feats` (row-major, `feats.rows × feats.cols`)
/// into `outs`, and the area where each is defined (`None`: tiny level, or no filters).
/// Planes are visited in order and each is shared by all the detectors' terms on it; each
/// detector still adds its terms in its own order, as dlib does.
pub(crate) fn saliencies(
    banks: &[&FilterBank],
    feats: &Fhog,
    outs: &mut [Vec<f32>],
    scratch: &mut Scratch,
) -> Vec<Option<Area>> {
    let (nr, nc) = (feats.rows, feats.cols);
    for out in outs.iter_mut() {
        out.clear();
        out.resize(nr * nc, 0.0);
    }
    let mut areas = vec![None; banks.len()];
    if nr == 0 || nc == 0 {
        return areas;
    }
    let mut done = vec![0usize; banks.len()];
    for plane in 0..PLANES {
        let mut interleaved = false;
        for (d, bank) in banks.iter().enumerate() {
            let FilterBank::Separable { terms } = bank else { continue };
            while let Some(term) = terms.get(done[d]).filter(|t| t.plane == plane) {
                if !interleaved {
                    interleave_rows(feats.plane_with_slack(plane), nr, nc, scratch);
                    interleaved = true;
                }
                areas[d] = separable(nr, nc, term, &mut outs[d], scratch, done[d] > 0);
                done[d] += 1;
            }
        }
    }
    for (d, bank) in banks.iter().enumerate() {
        if let FilterBank::Full { rows, cols, filters } = bank {
            for (plane, filter) in filters.iter().enumerate().take(PLANES) {
                areas[d] = full(feats, plane, filter, *rows, *cols, &mut outs[d], plane > 0);
            }
        }
    }
    areas
}

/// Copies a plane into `scratch.quads`, 4 rows interleaved (rows past the end are zeros), and
/// notes which row groups are all zeros.
fn interleave_rows(plane: &[f32], nr: usize, nc: usize, scratch: &mut Scratch) {
    let groups = nr.div_ceil(4);
    scratch.quads.clear();
    // Slack: the last column block's windows may read a few quads past a row group's end.
    scratch.quads.resize(groups * nc + 4, [0.0; 4]);
    scratch.zero_groups.clear();
    for group in 0..groups {
        let dst = &mut scratch.quads[group * nc..][..nc];
        let mut zero = true;
        for j in 0..4.min(nr - group * 4) {
            for (quad, &v) in dst.iter_mut().zip(&plane[(group * 4 + j) * nc..][..nc]) {
                quad[j] = v;
                zero &= v == 0.0;
            }
        }
        scratch.zero_groups.push(zero);
    }
}

/// `Σ_n window[n] · taps[n]` over quads, in dlib's three interleaved partial sums (its SIMD
/// columns) or one running sum (its scalar tail). dlib starts each sum at 0; starting at the
/// first product instead differs only in the sign of a zero sum, which no comparison or
/// score can see.
#[inline(always)]
fn dot(window: &[Quad], taps: &[Quad], interleaved: bool) -> Quad {
    let window = &window[..taps.len()];
    let term = |n: usize| mul(window[n], taps[n]);
    if !interleaved || taps.len() < 3 {
        // With fewer than three taps dlib's interleaved loop does not run either.
        let mut s = term(0);
        for n in 1..taps.len() {
            s = add(s, term(n));
        }
        return s;
    }
    let (mut s0, mut s1, mut s2) = (term(0), term(1), term(2));
    let mut n = 3;
    while n + 2 < taps.len() {
        s0 = add(s0, term(n));
        s1 = add(s1, term(n + 1));
        s2 = add(s2, term(n + 2));
        n += 3;
    }
    for i in n..taps.len() {
        s0 = add(s0, term(i));
    }
    add(s0, add(s1, s2))
}

/// dlib's sums for 10 taps, written out (the frontal detector's filters are 10 × 10).
#[inline(always)]
fn dot10(w: &[Quad], t: &[Quad; 10], interleaved: bool) -> Quad {
    let w: &[Quad; 10] = w[..10].try_into().expect("10 quads");
    let p = |n: usize| mul(w[n], t[n]);
    if interleaved {
        let s0 = add(add(add(p(0), p(3)), p(6)), p(9));
        let s1 = add(add(p(1), p(4)), p(7));
        let s2 = add(add(p(2), p(5)), p(8));
        add(s0, add(s1, s2))
    } else {
        let mut s = p(0);
        for n in 1..10 {
            s = add(s, p(n));
        }
        s
    }
}

/// A row or column filter, as the passes below use it.
trait Taps {
    /// `Σ_n window[n] · taps[n]` in dlib's order for the column kind.
    fn dot(&self, window: &[Quad], interleaved: bool) -> Quad;
}

/// Any number of taps.
struct AnyTaps<'a>(&'a [Quad]);

impl Taps for AnyTaps<'_> {
    #[inline(always)]
    fn dot(&self, window: &[Quad], interleaved: bool) -> Quad {
        dot(window, self.0, interleaved)
    }
}

/// Ten taps, the frontal detector's case, with the sums written out.
struct TenTaps<'a>(&'a [Quad; 10]);

impl Taps for TenTaps<'_> {
    #[inline(always)]
    fn dot(&self, window: &[Quad], interleaved: bool) -> Quad {
        dot10(window, self.0, interleaved)
    }
}

/// The column layout both passes share.
struct Layout {
    nc: usize,
    /// Rows rounded up to a multiple of 4.
    nr4: usize,
    first_col: usize,
    /// First column past dlib's SIMD columns.
    split: usize,
    /// Column blocks of 4 from `first_col`.
    blocks: usize,
}

/// One separable term on the plane in `scratch.quads`: a row pass over every row, then a
/// column pass over the valid area.
fn separable(
    nr: usize,
    nc: usize,
    term: &Term,
    out: &mut [f32],
    scratch: &mut Scratch,
    accumulate: bool,
) -> Option<Area> {
    let area = valid_area(nr, nc, term.col.len(), term.row.len())?;
    let (first_col, end_col) = (area.left, area.right + 1);
    let layout = Layout {
        nc,
        nr4: nr.div_ceil(4) * 4,
        first_col,
        split: simd_end(first_col, end_col),
        blocks: (end_col - first_col).div_ceil(4),
    };
    let Scratch { quads, zero_groups, rows_filtered: tmp } = scratch;
    tmp.resize(layout.blocks * layout.nr4, [0.0; 4]);
    match <&[Quad; 10]>::try_from(&term.row[..]) {
        Ok(taps) => row_pass(&TenTaps(taps), quads, zero_groups, tmp, &layout),
        Err(_) => row_pass(&AnyTaps(&term.row), quads, zero_groups, tmp, &layout),
    }
    match <&[Quad; 10]>::try_from(&term.col[..]) {
        Ok(taps) => column_pass(&TenTaps(taps), tmp, out, &layout, area, accumulate),
        Err(_) => column_pass(&AnyTaps(&term.col), tmp, out, &layout, area, accumulate),
    }
    Some(area)
}

/// The row pass: every row group of `quads`, every column block, into `tmp` in the column
/// pass's layout. All-zero row groups give zeros without arithmetic.
#[inline(always)]
fn row_pass(taps: &impl Taps, quads: &[Quad], zero_groups: &[bool], tmp: &mut [Quad], g: &Layout) {
    for (group, &zero) in zero_groups.iter().enumerate() {
        let rows = &quads[group * g.nc..];
        for b in 0..g.blocks {
            let dst: &mut [Quad; 4] = (&mut tmp[b * g.nr4 + group * 4..][..4]).try_into().expect("4 quads");
            if zero {
                *dst = [[0.0; 4]; 4];
                continue;
            }
            // Four output columns, each as a quad of 4 rows, transposed into the column
            // pass's layout. Output column c's window starts at input column c - first_col.
            let interleaved = g.first_col + b * 4 < g.split;
            let w = &rows[b * 4..];
            let cols = [
                taps.dot(w, interleaved),
                taps.dot(&w[1..], interleaved),
                taps.dot(&w[2..], interleaved),
                taps.dot(&w[3..], interleaved),
            ];
            for (r, quad) in dst.iter_mut().enumerate() {
                *quad = [cols[0][r], cols[1][r], cols[2][r], cols[3][r]];
            }
        }
    }
}

/// The column pass: every column block, every output row of `area`, into `out`.
#[inline(always)]
fn column_pass(taps: &impl Taps, tmp: &[Quad], out: &mut [f32], g: &Layout, area: Area, accumulate: bool) {
    let end_col = area.right + 1;
    for b in 0..g.blocks {
        let c = g.first_col + b * 4;
        let column = &tmp[b * g.nr4..][..g.nr4];
        let interleaved = c < g.split;
        for r in area.top..=area.bottom {
            let value = taps.dot(&column[r - area.top..], interleaved);
            let dst = &mut out[r * g.nc + c..][..4.min(end_col - c)];
            if let Ok(dst) = <&mut [f32; 4]>::try_from(&mut *dst) {
                *dst = if accumulate { add(*dst, value) } else { value };
            } else {
                for (o, v) in dst.iter_mut().zip(value) {
                    store(o, v, accumulate);
                }
            }
        }
    }
}

/// One full filter (dlib's `float_spatially_filter_image`): the interleaved sums run across
/// each filter row and carry over from row to row.
fn full(
    feats: &Fhog,
    plane: usize,
    filter: &[f32],
    rows: usize,
    cols: usize,
    out: &mut [f32],
    accumulate: bool,
) -> Option<Area> {
    let (nr, nc) = (feats.rows, feats.cols);
    let area = valid_area(nr, nc, rows, cols)?;
    let input = feats.plane_with_slack(plane);
    let split = simd_end(area.left, area.right + 1);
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
            store(&mut out[r * nc + c], value, accumulate);
        }
    }
    Some(area)
}

#[cfg(test)]
mod tests {
    use super::super::fhog::SLACK;
    use super::*;

    fn feats(rows: usize, cols: usize) -> Fhog {
        let planes = (0..PLANES * rows * cols + SLACK).map(|i| ((i * 13) % 29) as f32 / 29.0).collect();
        Fhog { rows, cols, planes }
    }

    #[test]
    fn separable_and_full_filters_agree() {
        let f = feats(14, 23);
        let row: Vec<f32> = (0..10).map(|i| (i as f32 - 4.5) / 7.0).collect();
        let col: Vec<f32> = (0..10).map(|i| 1.0 / (1.0 + i as f32)).collect();
        let sep = FilterBank::Separable {
            terms: vec![Term::new(3, &SeparablePair { row: row.clone(), col: col.clone() })],
        };
        let mut filters = vec![vec![0.0f32; 100]; PLANES];
        for r in 0..10 {
            for c in 0..10 {
                filters[3][r * 10 + c] = col[r] * row[c];
            }
        }
        let full = FilterBank::Full { rows: 10, cols: 10, filters };
        let mut outs = vec![Vec::new(), Vec::new()];
        let areas = saliencies(&[&sep, &full], &f, &mut outs, &mut Scratch::default());
        let area = areas[0].unwrap();
        assert_eq!(areas[1], Some(area));
        assert_eq!(area, Area { top: 5, left: 5, bottom: 9, right: 18 });
        for r in area.top..=area.bottom {
            for c in area.left..=area.right {
                assert!((outs[0][r * 23 + c] - outs[1][r * 23 + c]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn small_levels_have_no_area() {
        let pair = SeparablePair { row: vec![1.0; 10], col: vec![1.0; 10] };
        let bank = FilterBank::Separable { terms: vec![Term::new(0, &pair)] };
        let (mut outs, mut s) = (vec![Vec::new()], Scratch::default());
        assert_eq!(saliencies(&[&bank], &feats(9, 40), &mut outs, &mut s), vec![None]);
        assert_eq!(saliencies(&[&bank], &Fhog::default(), &mut outs, &mut s), vec![None]);
        assert!(saliencies(&[&bank], &feats(10, 10), &mut outs, &mut s)[0].is_some());
    }
}
