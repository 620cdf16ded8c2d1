//! Sliding one detector's filters over a level's fHOG planes to get its score ("saliency")
//! image, with the float summation order of dlib's `float_spatially_filter_image_separable`
//! and `spatially_filter_image`, so scores match dlib's bit for bit.
//!
//! dlib sums each output in three interleaved partial sums (taps 0,3,6,…; 1,4,7,…; 2,5,8,…)
//! for columns its 8-wide SIMD loop covers, and in one running sum for the columns after it.

use super::fhog::{Fhog, PLANES};
use super::svd::SeparablePair;

/// One detector's filters over the 31 planes, in the form dlib would apply them.
#[derive(Clone, Debug)]
pub(crate) enum FilterBank {
    /// `(plane, pair)` terms in dlib's order (planes ascending, singular values descending).
    Separable { terms: Vec<(usize, SeparablePair)> },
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

/// Dot product of `taps` with `src[0..]` in dlib's three-way interleaved order.
fn dot_interleaved(src: impl Fn(usize) -> f32, taps: &[f32]) -> f32 {
    let mut sums = [0.0f32; 3];
    let mut n = 0;
    while n + 2 < taps.len() {
        for (k, sum) in sums.iter_mut().enumerate() {
            *sum += src(n + k) * taps[n + k];
        }
        n += 3;
    }
    for (i, &tap) in taps.iter().enumerate().skip(n) {
        sums[0] += src(i) * tap;
    }
    sums[0] + (sums[1] + sums[2])
}

/// Dot product in one running sum (dlib's scalar tail).
fn dot_sequential(src: impl Fn(usize) -> f32, taps: &[f32]) -> f32 {
    let mut sum = 0.0f32;
    for (i, &tap) in taps.iter().enumerate() {
        sum += src(i) * tap;
    }
    sum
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
pub(crate) fn saliency(bank: &FilterBank, feats: &Fhog, out: &mut Vec<f32>, scratch: &mut Scratch) -> Option<Area> {
    let (nr, nc) = (feats.rows, feats.cols);
    out.clear();
    out.resize(nr * nc, 0.0);
    if nr == 0 || nc == 0 {
        return None;
    }
    match bank {
        FilterBank::Separable { terms } => {
            let mut area = None;
            for (i, (plane, pair)) in terms.iter().enumerate() {
                area = separable(feats, *plane, pair, out, scratch, i > 0);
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

/// One separable term: a row pass into scratch over every row, then a column pass.
fn separable(
    feats: &Fhog,
    plane: usize,
    pair: &SeparablePair,
    out: &mut [f32],
    scratch: &mut Scratch,
    accumulate: bool,
) -> Option<Area> {
    let (nr, nc) = (feats.rows, feats.cols);
    let area = valid_area(nr, nc, pair.col.len(), pair.row.len())?;
    let input = feats.plane(plane);
    let (first_col, end_col) = (area.left, area.right + 1);
    let split = simd_end(first_col, end_col);
    let tmp = &mut scratch.rows_filtered;
    tmp.resize(nr * nc, 0.0);
    for r in 0..nr {
        let row = &input[r * nc..][..nc];
        for c in first_col..end_col {
            let src = |n: usize| row[c - first_col + n];
            tmp[r * nc + c] =
                if c < split { dot_interleaved(src, &pair.row) } else { dot_sequential(src, &pair.row) };
        }
    }
    let first_row = area.top;
    for r in area.top..=area.bottom {
        for c in first_col..end_col {
            let src = |m: usize| tmp[(r - first_row + m) * nc + c];
            let value = if c < split { dot_interleaved(src, &pair.col) } else { dot_sequential(src, &pair.col) };
            store(&mut out[r * nc + c], value, accumulate);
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
    let input = feats.plane(plane);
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
    use super::*;

    fn feats(rows: usize, cols: usize) -> Fhog {
        let planes = (0..PLANES * rows * cols).map(|i| ((i * 13) % 29) as f32 / 29.0).collect();
        Fhog { rows, cols, planes }
    }

    #[test]
    fn separable_and_full_filters_agree() {
        let f = feats(14, 23);
        let row: Vec<f32> = (0..10).map(|i| (i as f32 - 4.5) / 7.0).collect();
        let col: Vec<f32> = (0..10).map(|i| 1.0 / (1.0 + i as f32)).collect();
        let sep = FilterBank::Separable { terms: vec![(3, SeparablePair { row: row.clone(), col: col.clone() })] };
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
        let bank = FilterBank::Separable { terms: vec![(0, SeparablePair { row: vec![1.0; 10], col: vec![1.0; 10] })] };
        let (mut out, mut s) = (Vec::new(), Scratch::default());
        assert_eq!(saliency(&bank, &feats(9, 40), &mut out, &mut s), None);
        assert_eq!(saliency(&bank, &Fhog::default(), &mut out, &mut s), None);
        assert!(saliency(&bank, &feats(10, 10), &mut out, &mut s).is_some());
    }
}
