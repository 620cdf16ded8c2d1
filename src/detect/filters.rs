//! Sliding one detector's filters over a level's fHOG planes to get its score ("saliency")
//! image, with the float summation order of dlib's `float_spatially_filter_image_separable`
//! and `spatially_filter_image`, so scores match dlib's bit for bit.
//!
//! dlib sums each output in three interleaved partial sums (taps 0,3,6,…; 1,4,7,…; 2,5,8,…)
//! for columns its 8-wide SIMD loop covers, and in one running sum for the columns after it.

use super::fhog::{Fhog, PLANES};
use super::svd::SeparablePair;

/// Output columns per register block of the kernels (dlib's SIMD width).
const LANES: usize = 8;

/// A filter tap repeated across the lanes, aligned so the multiply can read it straight from
/// memory (SSE has no broadcast load).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(align(32))]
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

/// Reusable buffers for `saliency`.
#[derive(Default)]
pub(crate) struct Scratch {
    rows_filtered: Vec<f32>,
}

/// The detector's score at every position of `feats` (row-major, `feats.rows × feats.cols`),
/// and the area where it is defined; `None` if no position is (tiny level, or no filters).
pub(crate) fn saliency(
    bank: &FilterBank,
    feats: &Fhog,
    out: &mut Vec<f32>,
    scratch: &mut Scratch,
) -> Option<Area> {
    let (nr, nc) = (feats.rows, feats.cols);
    out.clear();
    out.resize(nr * nc, 0.0);
    if nr == 0 || nc == 0 {
        return None;
    }
    match bank {
        FilterBank::Separable { terms } => {
            let mut area = None;
            for (i, term) in terms.iter().enumerate() {
                area = separable(feats, term, out, scratch, i > 0);
            }
            area
        }
        FilterBank::Full { rows, cols, filters } => {
            let mut area = None;
            for (plane, filter) in filters.iter().enumerate().take(PLANES) {
                area = full(feats, plane, filter, *rows, *cols, out, plane > 0);
            }
            area
        }
    }
}

/// The taps, as a fixed-length slice when `N > 0` (so the kernels below unroll completely and
/// their bounds checks fold away), else as given.
#[inline(always)]
fn fixed<const N: usize>(taps: &[Splat]) -> &[Splat] {
    if N == 0 {
        taps
    } else {
        &taps[..N]
    }
}

/// `LANES` outputs under `taps`: output `k` is `Σ_n window[n·STRIDE + k] · taps[n]`, summed
/// in dlib's three interleaved partial sums (its SIMD columns) or in one running sum (its
/// scalar tail columns).
#[inline(always)]
fn block<const N: usize, const STRIDE: usize>(
    window: &[f32],
    taps: &[Splat],
    interleaved: bool,
) -> [f32; LANES] {
    let taps = fixed::<N>(taps);
    let window = &window[..(taps.len() - 1) * STRIDE + LANES];
    let at = |n: usize| -> &[f32; LANES] { window[n * STRIDE..][..LANES].try_into().expect("LANES values") };
    let mut s0 = [0.0f32; LANES];
    if !interleaved {
        for (n, tap) in taps.iter().enumerate() {
            let p = at(n);
            for k in 0..LANES {
                s0[k] += p[k] * tap.0[k];
            }
        }
        return s0;
    }
    let (mut s1, mut s2) = ([0.0f32; LANES], [0.0f32; LANES]);
    let mut n = 0;
    while n + 2 < taps.len() {
        let (p0, p1, p2) = (at(n), at(n + 1), at(n + 2));
        let (t0, t1, t2) = (&taps[n].0, &taps[n + 1].0, &taps[n + 2].0);
        for k in 0..LANES {
            s0[k] += p0[k] * t0[k];
            s1[k] += p1[k] * t1[k];
            s2[k] += p2[k] * t2[k];
        }
        n += 3;
    }
    for (i, tap) in taps.iter().enumerate().skip(n) {
        let p = at(i);
        for k in 0..LANES {
            s0[k] += p[k] * tap.0[k];
        }
    }
    std::array::from_fn(|k| s0[k] + (s1[k] + s2[k]))
}

/// One separable term: a row pass into scratch over every row, then a column pass. Taps of
/// the frontal detector's length get a specialised copy.
fn separable(
    feats: &Fhog,
    term: &Term,
    out: &mut [f32],
    scratch: &mut Scratch,
    accumulate: bool,
) -> Option<Area> {
    match (term.row.len(), term.col.len()) {
        (10, 10) => separable_with::<10, 10>(feats, term, out, scratch, accumulate),
        _ => separable_with::<0, 0>(feats, term, out, scratch, accumulate),
    }
}

/// `separable` for `ROW`/`COL` taps (0: any number). The row pass stores its output in column
/// blocks of `LANES`, each block's rows consecutive, so the column pass reads one contiguous
/// window per output block.
fn separable_with<const ROW: usize, const COL: usize>(
    feats: &Fhog,
    term: &Term,
    out: &mut [f32],
    scratch: &mut Scratch,
    accumulate: bool,
) -> Option<Area> {
    let (nr, nc) = (feats.rows, feats.cols);
    let area = valid_area(nr, nc, term.col.len(), term.row.len())?;
    let input = feats.plane_with_slack(term.plane);
    let (first_col, end_col) = (area.left, area.right + 1);
    let split = simd_end(first_col, end_col);
    let blocks = (end_col - first_col).div_ceil(LANES);
    let tmp = &mut scratch.rows_filtered;
    tmp.resize(blocks * nr * LANES, 0.0);
    for r in 0..nr {
        // `input` continues past each row (into the next, then into the slack), so a block's
        // window may run over the row's end; those lanes are never kept.
        let row = &input[r * nc..];
        for b in 0..blocks {
            let c = first_col + b * LANES;
            let value = block::<ROW, 1>(&row[b * LANES..], &term.row, c < split);
            tmp[(b * nr + r) * LANES..][..LANES].copy_from_slice(&value);
        }
    }
    for b in 0..blocks {
        let c = first_col + b * LANES;
        let width = LANES.min(end_col - c);
        let column = &tmp[b * nr * LANES..][..nr * LANES];
        for r in area.top..=area.bottom {
            let value = block::<COL, LANES>(&column[(r - area.top) * LANES..], &term.col, c < split);
            for (o, v) in out[r * nc + c..][..width].iter_mut().zip(value) {
                store(o, v, accumulate);
            }
        }
    }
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
        let (mut a, mut b, mut s) = (Vec::new(), Vec::new(), Scratch::default());
        let area = saliency(&sep, &f, &mut a, &mut s).unwrap();
        assert_eq!(saliency(&full, &f, &mut b, &mut s), Some(area));
        assert_eq!(area, Area { top: 5, left: 5, bottom: 9, right: 18 });
        for r in area.top..=area.bottom {
            for c in area.left..=area.right {
                assert!((a[r * 23 + c] - b[r * 23 + c]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn small_levels_have_no_area() {
        let pair = SeparablePair { row: vec![1.0; 10], col: vec![1.0; 10] };
        let bank = FilterBank::Separable { terms: vec![Term::new(0, &pair)] };
        let (mut out, mut s) = (Vec::new(), Scratch::default());
        assert_eq!(saliency(&bank, &feats(9, 40), &mut out, &mut s), None);
        assert_eq!(saliency(&bank, &Fhog::default(), &mut out, &mut s), None);
        assert!(saliency(&bank, &feats(10, 10), &mut out, &mut s).is_some());
    }
}
