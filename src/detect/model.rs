//! Reading dlib's serialised `object_detector<scan_fhog_pyramid<pyramid_down<6>>>` into the
//! detector's settings and filter banks, checking everything so that a model that reads can run
//! on any image.

use super::fhog::PLANES;
use super::filters::{FilterBank, Term};
use super::serialize::{FormatError, Reader};
use super::svd;

/// Largest fHOG filter side and cell size accepted from a file (the frontal detector's are 10
/// and 8); they bound the work a crafted file can ask for.
const MAX_FILTER_SIDE: usize = 256;
const MAX_CELL_SIZE: usize = 1024;

/// dlib's `test_box_overlap`: two boxes overlap when their intersection is more than `iou` of
/// their bounding box, or more than `covered` of either box.
#[derive(Clone, Copy, Debug)]
pub(crate) struct OverlapTest {
    pub iou: f64,
    pub covered: f64,
}

/// One weight vector of the detector: its filters and its threshold (dlib's `w(dims)`).
#[derive(Clone, Debug)]
pub(crate) struct Filter {
    pub bank: FilterBank,
    pub threshold: f64,
}

/// The scanner settings (`scan_fhog_pyramid`) the filters were trained with.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Scanner {
    pub cell_size: usize,
    pub padding: usize,
    /// Filter size in cells, padding included (`get_fhog_window_height/width`).
    pub filter_rows: usize,
    pub filter_cols: usize,
    pub max_levels: u64,
    pub min_level_width: u64,
    pub min_level_height: u64,
}

/// A whole detector file.
#[derive(Clone, Debug)]
pub(crate) struct Model {
    pub scanner: Scanner,
    pub overlap: OverlapTest,
    pub filters: Vec<Filter>,
}

/// Reads an `object_detector` (versions 1 and 2 of its format), rejecting trailing bytes.
pub(crate) fn read_model(bytes: &[u8]) -> Result<Model, FormatError> {
    let mut r = Reader::new(bytes);
    let (scanner, overlap, weights) = match r.i32()? {
        1 => {
            let scanner = read_scanner(&mut r)?;
            let w = read_weights(&mut r, &scanner)?;
            (scanner, read_overlap(&mut r)?, vec![w])
        }
        2 => {
            let scanner = read_scanner(&mut r)?;
            let overlap = read_overlap(&mut r)?;
            let count = r.len(r.remaining() / 4, "number of detectors")?;
            let weights =
                (0..count).map(|_| read_weights(&mut r, &scanner)).collect::<Result<Vec<_>, _>>()?;
            (scanner, overlap, weights)
        }
        v => return Err(r.error(0, format!("unsupported object_detector version {v}"))),
    };
    if r.remaining() != 0 {
        return Err(r.error(r.position(), "unexpected bytes after the detector"));
    }
    let filters = weights
        .into_iter()
        .map(|(at, w)| build_filter(&scanner, &w).ok_or_else(|| r.error(at, "weights too large")))
        .collect::<Result<_, _>>()?;
    Ok(Model { scanner, overlap, filters })
}

/// `scan_fhog_pyramid` deserialisation (version 1), with the filter size it implies.
fn read_scanner(r: &mut Reader<'_>) -> Result<Scanner, FormatError> {
    let at = r.position();
    let version = r.i32()?;
    if version != 1 {
        return Err(r.error(at, format!("unsupported scan_fhog_pyramid version {version}")));
    }
    // The cached feature pyramid (`feats`): its capacity, then its size, which is 0 in any
    // saved detector (dlib saves a fresh copy of the scanner's configuration).
    let _capacity = r.u64()?;
    let at = r.position();
    if r.u64()? != 0 {
        return Err(r.error(at, "a scanner with cached features is not supported"));
    }
    let at = r.position();
    let cell_size = r.i32()?;
    // Cell size 1 uses a separate fHOG routine in dlib, which is not ported.
    let cell_size = usize::try_from(cell_size)
        .ok()
        .filter(|c| (2..=MAX_CELL_SIZE).contains(c))
        .ok_or_else(|| r.error(at, format!("cell size {cell_size} not supported")))?;
    let padding = bounded(r, MAX_FILTER_SIDE as u64, "padding")? as usize;
    let window_width = bounded(r, (MAX_FILTER_SIDE * MAX_CELL_SIZE) as u64, "window width")?;
    let window_height = bounded(r, (MAX_FILTER_SIDE * MAX_CELL_SIZE) as u64, "window height")?;
    let max_levels = r.u64()?;
    let min_level_width = r.u64()?;
    let min_level_height = r.u64()?;
    let at = r.position();
    if !r.f64()?.is_finite() {
        return Err(r.error(at, "nuclear norm regularisation strength is not finite"));
    }
    let at = r.position();
    let filter_cols = filter_side(window_width, cell_size, padding);
    let filter_rows = filter_side(window_height, cell_size, padding);
    let fits = |side: usize| (1..=MAX_FILTER_SIDE).contains(&side);
    if window_width == 0 || window_height == 0 || !fits(filter_cols) || !fits(filter_rows) {
        return Err(r.error(at, format!("detection window {window_width}×{window_height} not supported")));
    }
    let dims = r.i64()?;
    if dims != (filter_rows * filter_cols * PLANES) as i64 {
        let implied = format!("{filter_rows}×{filter_cols}×{PLANES}");
        return Err(r.error(at, format!("{dims} dimensions, the settings imply {implied}")));
    }
    Ok(Scanner {
        cell_size,
        padding,
        filter_rows,
        filter_cols,
        max_levels,
        min_level_width,
        min_level_height,
    })
}

/// An unsigned integer no larger than `max`.
fn bounded(r: &mut Reader<'_>, max: u64, what: &str) -> Result<u64, FormatError> {
    let at = r.position();
    let v = r.u64()?;
    if v > max {
        return Err(r.error(at, format!("{what} {v} is too large")));
    }
    Ok(v)
}

/// Cells across a detection window of `pixels` (dlib's `compute_fhog_window_size`:
/// `image_to_fhog` of the window centred on the origin, grown by the padding).
fn filter_side(pixels: u64, cell_size: usize, padding: usize) -> usize {
    let pixels = pixels as i64;
    let first = -(pixels / 2);
    let last = first + pixels - 1;
    // `image_to_fhog` of a point: a one-pixel border, then cells (C++ division truncates).
    let to_cell = |p: i64| (p - 1) / cell_size as i64 - 1;
    (to_cell(last) - to_cell(first) + 1).max(0) as usize + 2 * padding
}

/// `test_box_overlap` deserialisation: two thresholds in `[0, 1]`.
fn read_overlap(r: &mut Reader<'_>) -> Result<OverlapTest, FormatError> {
    let mut fraction = |what: &str| {
        let at = r.position();
        let v = r.f64()?;
        if (0.0..=1.0).contains(&v) {
            Ok(v)
        } else {
            Err(r.error(at, format!("{what} {v} is not in [0, 1]")))
        }
    };
    Ok(OverlapTest { iou: fraction("overlap threshold")?, covered: fraction("covered threshold")? })
}

/// One weight vector (`matrix<double,0,1>` of `dims + 1` finite values), with its offset.
fn read_weights(r: &mut Reader<'_>, s: &Scanner) -> Result<(usize, Vec<f64>), FormatError> {
    let at = r.position();
    let expected = s.filter_rows * s.filter_cols * PLANES + 1;
    // dlib writes the sizes negated (its newer matrix format) and reads either sign.
    let rows = r.i64()?.unsigned_abs();
    let cols = r.i64()?.unsigned_abs();
    if rows != expected as u64 || cols != 1 {
        return Err(r.error(at, format!("a {rows}×{cols} weight matrix, expected {expected}×1")));
    }
    let mut w = Vec::with_capacity(expected.min(r.remaining() / 2));
    for _ in 0..expected {
        let value_at = r.position();
        let v = r.f64()?;
        if !v.is_finite() {
            return Err(r.error(value_at, format!("weight {v} is not finite")));
        }
        w.push(v);
    }
    Ok((at, w))
}

/// dlib's `build_fhog_filterbank` for one weight vector, choosing between full and separable
/// filters as `apply_filters_to_fhog` does. `None` if any float filter value overflows.
fn build_filter(s: &Scanner, w: &[f64]) -> Option<Filter> {
    let (rows, cols) = (s.filter_rows, s.filter_cols);
    let size = rows * cols;
    let mut pairs = Vec::new();
    let mut full = Vec::with_capacity(PLANES);
    for plane in 0..PLANES {
        let values = &w[plane * size..][..size];
        full.push(values.iter().map(|&v| v as f32).collect::<Vec<f32>>());
        pairs.extend(svd::separable_pairs(&svd::matrix(rows, cols, values)).into_iter().map(|p| (plane, p)));
    }
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    if !full.iter().all(|f| finite(f)) || !pairs.iter().all(|(_, p)| finite(&p.row) && finite(&p.col)) {
        return None;
    }
    // dlib runs the separable terms unless they would cost more than the full filters.
    let bank = if pairs.len() as f64 > (PLANES * rows.min(cols)) as f64 / 3.0 {
        FilterBank::Full { rows, cols, filters: full }
    } else {
        FilterBank::Separable { terms: pairs.iter().map(|(plane, p)| Term::new(*plane, p)).collect() }
    };
    Some(Filter { bank, threshold: w[size * PLANES] })
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRONTAL: &[u8] = include_bytes!("frontal_face_detector.dat");

    /// A deterministic byte generator for the corruption tests.
    fn lcg(seed: &mut u64) -> u64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *seed >> 33
    }

    #[test]
    fn the_frontal_detector_reads() {
        let m = read_model(FRONTAL).unwrap();
        assert_eq!(m.filters.len(), 5);
        let s = m.scanner;
        assert_eq!((s.filter_rows, s.filter_cols, s.cell_size, s.padding), (10, 10, 8, 0));
        assert_eq!((s.min_level_width, s.min_level_height, s.max_levels), (64, 64, 1000));
        assert!(m.filters.iter().all(|f| matches!(f.bank, FilterBank::Separable { .. })));
        assert!(m.filters.iter().all(|f| f.threshold.is_finite()));
    }

    #[test]
    fn every_truncation_is_an_error() {
        let n = FRONTAL.len();
        let cuts = (0..400).chain((400..n).step_by(397)).chain(n - 100..n);
        for cut in cuts {
            assert!(read_model(&FRONTAL[..cut]).is_err(), "prefix {cut} read");
        }
        let mut longer = FRONTAL.to_vec();
        longer.push(0);
        assert!(read_model(&longer).is_err());
    }

    #[test]
    fn flipped_and_random_bytes_never_panic() {
        let mut seed = 7;
        for i in 0..300 {
            let mut bytes = FRONTAL.to_vec();
            // The header in full, then anywhere.
            let at = if i < 120 { i } else { lcg(&mut seed) as usize % bytes.len() };
            bytes[at] ^= 1 << (lcg(&mut seed) % 8);
            let _ = read_model(&bytes);
        }
        for len in [0, 1, 2, 10, 1000, 100_000] {
            let bytes: Vec<u8> = (0..len).map(|_| lcg(&mut seed) as u8).collect();
            assert!(read_model(&bytes).is_err());
        }
    }

    #[test]
    fn the_window_implies_the_filter_size() {
        assert_eq!(filter_side(80, 8, 0), 10);
        assert_eq!(filter_side(80, 8, 1), 12);
        assert_eq!(filter_side(1, 8, 0), 1);
        assert_eq!(filter_side(64, 8, 1), 10);
    }
}
