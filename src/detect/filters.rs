//! Sliding the detectors' filters over a level's fHOG planes to get their score ("saliency")
//! images, with the float summation order of dlib's `float_spatially_filter_image_separable`
//! and `spatially_filter_image`, so scores match dlib's bit for bit.
//!
//! dlib sums each output in three interleaved partial sums (taps 0,3,6,…; 1,4,7,…; 2,5,8,…)
//! for columns its 8-wide SIMD loop covers, and in one running sum for the columns after it.
//! Each pass here works on 4 outputs at once across the direction it does not filter: the
//! row pass on 4 rows (reading a plane stored 4 rows interleaved), the column pass on 4
//! columns, so every load is a whole, non-overlapping group of 4.

use super::fhog::{Fhog, PLANES};
use super::svd::SeparablePair;

/// Outputs per register block of the kernels.
const LANES: usize = 4;

/// A filter tap repeated across the lanes, aligned so the multiply can read it straight from
/// memory (SSE has no broadcast load).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(align(16))]
pub(crate) struct Splat([f32; LANES]);

/// One separable term of a filter bank: a row filter and a column filter on one plane.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Term {
    pub plane: usize,
    row: Vec<Splat>,
    col: Vec<Splat>,
}

impl Term {
    pub(crate) fn new(plane: usize, pair: &SeparablePair) -> Self {
        let splat = |taps: &[f32]| taps.iter().map(|&t| Splat([t; LANES])).collect();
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
    /// The current plane, 4 rows interleaved (`[row / 4][column][row % 4]`), then slack.
    quads: Vec<f32>,
    /// Whether each group of 4 rows of `quads` is all zeros (the padding, or blank image).
    zero_quads: Vec<bool>,
    /// The row pass output, in blocks of 4 columns (`[column / 4][row][column % 4]`).
    rows_filtered: Vec<f32>,
}

/// The plane geometry the separable kernels share.
struct Geometry {
    nr: usize,
    nc: usize,
    /// Rows rounded up to a multiple of `LANES`.
    nr4: usize,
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
    let geometry = Geometry { nr, nc, nr4: nr.div_ceil(LANES) * LANES };
    let mut done = vec![0usize; banks.len()];
    for plane in 0..PLANES {
        let mut interleaved = false;
        for (d, bank) in banks.iter().enumerate() {
            let FilterBank::Separable { terms } = bank else { continue };
            while let Some(term) = terms.get(done[d]).filter(|t| t.plane == plane) {
                if !interleaved {
                    interleave_rows(feats.plane_with_slack(plane), &geometry, scratch);
                    interleaved = true;
                }
                areas[d] = separable(&geometry, term, &mut outs[d], scratch, done[d] > 0);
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
/// notes which groups of 4 rows are all zeros.
fn interleave_rows(plane: &[f32], g: &Geometry, scratch: &mut Scratch) {
    let groups = g.nr4 / LANES;
    scratch.quads.clear();
    // Slack: the last column block's windows may read a few groups past a row group's end.
    scratch.quads.resize((groups * g.nc + 4 * LANES) * LANES, 0.0);
    scratch.zero_quads.clear();
    for group in 0..groups {
        let dst = &mut scratch.quads[group * g.nc * LANES..][..g.nc * LANES];
        let mut zero = true;
        for j in 0..LANES.min(g.nr - group * LANES) {
            let src = &plane[(group * LANES + j) * g.nc..][..g.nc];
            for (quad, &v) in dst.chunks_exact_mut(LANES).zip(src) {
                quad[j] = v;
                zero &= v == 0.0;
            }
        }
        scratch.zero_quads.push(zero);
    }
}

/// Runs `f` on the taps, copied into a fixed-size local array when `N > 0` so that the kernels
/// below unroll completely, keep the taps in registers and lose their bounds checks.
#[inline(always)]
fn with_taps<const N: usize, R>(taps: &[Splat], f: impl FnOnce(&[Splat]) -> R) -> R {
    if N == 0 {
        f(taps)
    } else {
        let local: [Splat; N] = std::array::from_fn(|n| taps[n]);
        f(&local)
    }
}

/// `LANES` outputs under `taps`: output `k` is `Σ_n window[n·STRIDE + k] · taps[n]`, summed
/// in dlib's three interleaved partial sums (its SIMD columns) or in one running sum (its
/// scalar tail columns). dlib starts each sum at 0; starting at the first product instead
/// differs only in the sign of a zero sum, which no comparison or score can see.
#[inline(always)]
fn block<const STRIDE: usize>(window: &[f32], taps: &[Splat], interleaved: bool) -> [f32; LANES] {
    let window = &window[..(taps.len() - 1) * STRIDE + LANES];
    let load = |n: usize| -> [f32; LANES] { window[n * STRIDE..][..LANES].try_into().expect("LANES values") };
    let product = |n: usize| -> [f32; LANES] {
        let p = load(n);
        std::array::from_fn(|k| p[k] * taps[n].0[k])
    };
    let add = |sum: &mut [f32; LANES], n: usize| {
        let p = load(n);
        for k in 0..LANES {
            sum[k] += p[k] * taps[n].0[k];
        }
    };
    if !interleaved || taps.len() < 3 {
        // With fewer than three taps dlib's interleaved loop does not run either.
        let mut s = product(0);
        for n in 1..taps.len() {
            add(&mut s, n);
        }
        return s;
    }
    let (mut s0, mut s1, mut s2) = (product(0), product(1), product(2));
    let mut n = 3;
    while n + 2 < taps.len() {
        add(&mut s0, n);
        add(&mut s1, n + 1);
        add(&mut s2, n + 2);
        n += 3;
    }
    for i in n..taps.len() {
        add(&mut s0, i);
    }
    std::array::from_fn(|k| s0[k] + (s1[k] + s2[k]))
}

/// One separable term on the plane in `scratch.quads`: a row pass over every row, then a
/// column pass. Taps of the frontal detector's length get a specialised copy.
fn separable(
    g: &Geometry,
    term: &Term,
    out: &mut [f32],
    scratch: &mut Scratch,
    accumulate: bool,
) -> Option<Area> {
    match (term.row.len(), term.col.len()) {
        (10, 10) => separable_with::<10, 10>(g, term, out, scratch, accumulate),
        _ => separable_with::<0, 0>(g, term, out, scratch, accumulate),
    }
}

/// `separable` for `ROW`/`COL` taps (0: any number).
fn separable_with<const ROW: usize, const COL: usize>(
    g: &Geometry,
    term: &Term,
    out: &mut [f32],
    scratch: &mut Scratch,
    accumulate: bool,
) -> Option<Area> {
    let (nr, nc, nr4) = (g.nr, g.nc, g.nr4);
    let area = valid_area(nr, nc, term.col.len(), term.row.len())?;
    let (first_col, end_col) = (area.left, area.right + 1);
    let split = simd_end(first_col, end_col);
    let blocks = (end_col - first_col).div_ceil(LANES);
    let Scratch { quads, zero_quads, rows_filtered: tmp } = scratch;
    tmp.resize(blocks * nr4 * LANES, 0.0);
    with_taps::<ROW, _>(&term.row, |taps| {
        for (group, &zero) in zero_quads.iter().enumerate() {
            let rows = &quads[group * nc * LANES..];
            for b in 0..blocks {
                let at = |r: usize| (b * nr4 + group * LANES + r) * LANES;
                if zero {
                    tmp[at(0)..at(LANES)].fill(0.0);
                    continue;
                }
                // Four output columns, each as a group of 4 rows, then transposed into the
                // column pass's layout. The window of output column c starts at input column
                // c - first_col.
                let interleaved = first_col + b * LANES < split;
                let column = |i: usize| block::<LANES>(&rows[(b * LANES + i) * LANES..], taps, interleaved);
                let cols = [column(0), column(1), column(2), column(3)];
                let dst = &mut tmp[at(0)..at(LANES)];
                for (r, dst) in dst.chunks_exact_mut(LANES).enumerate() {
                    for (i, d) in dst.iter_mut().enumerate() {
                        *d = cols[i][r];
                    }
                }
            }
        }
    });
    with_taps::<COL, _>(&term.col, |taps| {
        for b in 0..blocks {
            let c = first_col + b * LANES;
            let width = LANES.min(end_col - c);
            let column = &tmp[b * nr4 * LANES..][..nr4 * LANES];
            for r in area.top..=area.bottom {
                let value = block::<LANES>(&column[(r - area.top) * LANES..], taps, c < split);
                for (o, v) in out[r * nc + c..][..width].iter_mut().zip(value) {
                    store(o, v, accumulate);
                }
            }
        }
    });
    Some(area)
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
