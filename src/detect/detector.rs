//! dlib's frontal face detector (`get_frontal_face_detector()`, an
//! `object_detector<scan_fhog_pyramid<pyramid_down<6>>>`) in Rust: it reads dlib's serialised
//! detector, and finds faces by sliding its fHOG filters over an image pyramid, with dlib's
//! thresholds, box mapping and non-maximum suppression, so the output equals Python's
//! `detector.run(img, upsample, 0.0)`.

use super::fhog::{self, Fhog, PLANES};
use super::filters::{self, FilterBank, Saliency, Scratch, Term};
use super::pyramid::{self, Planar};
use super::serialize::{FormatError, Reader};
use super::svd;
use super::types::{Detection, FaceBox};

/// dlib's detector, serialised by `tools/export_dlib_detector.py` (Boost Software License).
const FRONTAL: &[u8] = include_bytes!("frontal_face_detector.dat");

/// Upsampling stops (and `detect` finds nothing) past this many pixels, about 400 MB of RGB.
const MAX_UPSAMPLED_PIXELS: usize = 1 << 27;

/// Largest fHOG filter side and cell size accepted from a file (the frontal detector's are 10
/// and 8); they bound the work a crafted file can ask for.
const MAX_FILTER_SIDE: usize = 256;
const MAX_CELL_SIZE: usize = 1024;

/// dlib's `test_box_overlap`: two boxes overlap when their intersection is more than
/// `iou` of their bounding box, or more than `covered` of either box.
#[derive(Clone, Copy, Debug)]
struct OverlapTest {
    iou: f64,
    covered: f64,
}

/// One weight vector of the detector: its filters and its threshold (dlib's `w(dims)`).
#[derive(Clone, Debug)]
struct Filter {
    bank: FilterBank,
    threshold: f64,
}

/// The scanner settings (`scan_fhog_pyramid`) the filters were trained with.
#[derive(Clone, Copy, Debug)]
struct Scanner {
    cell_size: usize,
    padding: usize,
    /// Filter size in cells, including the padding (`get_fhog_window_height/width`).
    filter_rows: usize,
    filter_cols: usize,
    max_levels: u64,
    min_level_width: u64,
    min_level_height: u64,
}

/// A face detector: dlib's HOG filters plus the settings to run them.
#[derive(Clone, Debug)]
pub struct FaceDetector {
    scanner: Scanner,
    overlap: OverlapTest,
    filters: Vec<Filter>,
}

impl FaceDetector {
    /// dlib's frontal face detector (five filters: front, left, right, front rotated left and
    /// right), embedded in the program.
    #[must_use]
    pub fn frontal() -> Self {
        Self::from_bytes(FRONTAL).expect("the embedded frontal face detector parses")
    }

    /// Reads a detector in dlib's serialisation of
    /// `object_detector<scan_fhog_pyramid<pyramid_down<6>>>` (what Python's `detector.save()`
    /// writes). Everything is checked (versions, sizes, finite numbers, no trailing bytes), so a
    /// detector that parses can run on any image.
    ///
    /// # Errors
    /// A [`FormatError`] naming the byte offset of the first thing that is wrong.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, FormatError> {
        let mut r = Reader::new(bytes);
        let start = r.position();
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
            v => return Err(r.error(start, format!("unsupported object_detector version {v}"))),
        };
        if r.remaining() != 0 {
            return Err(r.error(r.position(), "unexpected bytes after the detector"));
        }
        let filters = weights
            .into_iter()
            .map(|(offset, w)| build_filter(&scanner, &w).ok_or_else(|| r.error(offset, "weights too large")))
            .collect::<Result<_, _>>()?;
        Ok(Self { scanner, overlap, filters })
    }

    /// The faces in `image`, as Python's `detector.run(image, upsample, 0.0)` finds them:
    /// boxes in `image`'s pixels, best score first, after non-maximum suppression.
    ///
    /// `upsample` doubles the image that many times first (dlib's `pyramid_up`), to find faces
    /// smaller than the 80×80 detection window; each step costs about four times the last.
    /// Images too small for the window find nothing; so does an upsampled image beyond about
    /// 134 million pixels.
    #[must_use]
    pub fn detect(&self, image: &image::RgbImage, upsample: u32) -> Vec<Detection> {
        self.detect_with_threshold(image, upsample, 0.0)
    }

    /// [`detect`](Self::detect) with dlib's `adjust_threshold` added to every filter's
    /// threshold: negative values return weaker candidates too, positive ones fewer.
    #[must_use]
    pub fn detect_with_threshold(
        &self,
        image: &image::RgbImage,
        upsample: u32,
        adjust: f64,
    ) -> Vec<Detection> {
        let (width, height) = (image.width() as usize, image.height() as usize);
        let mut size = (width, height);
        for _ in 0..upsample {
            match pyramid::pyramid_up2_size(size.0, size.1) {
                Some(next) if next.0.saturating_mul(next.1) <= MAX_UPSAMPLED_PIXELS => size = next,
                _ => return Vec::new(),
            }
        }
        let mut img = Planar::from_interleaved(width, height, image.as_raw());
        for _ in 0..upsample {
            img = pyramid::pyramid_up2(&img);
        }
        let mut found = self.run(&img, adjust);
        for d in &mut found {
            d.face = pyramid::rect_down2(d.face, upsample as usize);
        }
        found
    }

    /// dlib's `object_detector::operator()`: every filter over every pyramid level, candidates
    /// sorted by score, then greedy non-maximum suppression across all filters.
    fn run(&self, img: &Planar, adjust: f64) -> Vec<Detection> {
        let s = &self.scanner;
        let levels =
            pyramid::level_count(img.width, img.height, s.min_level_width, s.min_level_height, s.max_levels);
        let feats = self.feature_pyramid(img, levels);
        let banks: Vec<&FilterBank> = self.filters.iter().map(|f| &f.bank).collect();
        let mut found: Vec<Vec<(f32, FaceBox)>> = vec![Vec::new(); self.filters.len()];
        let mut scratch = Scratch::default();
        let mut saliency = vec![Saliency::default(); self.filters.len()];
        for (level, level_feats) in feats.iter().enumerate() {
            filters::saliencies(&banks, level_feats, &mut saliency, &mut scratch);
            for ((filter, scores), found) in self.filters.iter().zip(&saliency).zip(&mut found) {
                self.scan(scores, level, filter.threshold + adjust, found);
            }
        }
        let mut candidates = Vec::new();
        for (index, (filter, mut found)) in self.filters.iter().zip(found).enumerate() {
            // dlib sorts with std::sort (unstable); exact ties between scores are vanishingly
            // rare, and a stable sort keeps them in scan order.
            found.sort_by(|a, b| b.0.total_cmp(&a.0));
            candidates.extend(found.into_iter().map(|(score, face)| Detection {
                face,
                score: f64::from(score) - filter.threshold,
                filter: index,
            }));
        }
        if self.filters.len() > 1 {
            candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
        }
        suppress_overlaps(candidates, self.overlap)
    }

    /// The fHOG of every pyramid level: the image, then each `pyramid_down<6>` of the last.
    fn feature_pyramid(&self, img: &Planar, levels: usize) -> Vec<Fhog> {
        let s = &self.scanner;
        let extract = |level: &Planar| fhog::extract(level, s.cell_size, s.filter_rows, s.filter_cols);
        let mut feats = Vec::with_capacity(levels);
        feats.push(extract(img));
        let mut current: Option<Planar> = None;
        for _ in 1..levels {
            let next = pyramid::pyramid_down6(current.as_ref().unwrap_or(img));
            feats.push(extract(&next));
            current = Some(next);
        }
        feats
    }

    /// Every position of `area` scoring at least `threshold`, with its box in the image.
    fn scan(&self, saliency: &Saliency, level: usize, threshold: f64, found: &mut Vec<(f32, FaceBox)>) {
        let Some(area) = saliency.area else { return };
        for r in area.top..=area.bottom {
            for c in area.left..=area.right {
                let score = saliency.at(area, r, c);
                if f64::from(score) >= threshold {
                    found.push((score, pyramid::rect_up6(self.cells_to_pixels(self.window_at(c, r)), level)));
                }
            }
        }
    }

    /// dlib's `centered_rect(point(c, r), w, h)` for the detection box (filter minus padding).
    fn window_at(&self, c: usize, r: usize) -> FaceBox {
        let s = &self.scanner;
        let w = (s.filter_cols - 2 * s.padding) as i64;
        let h = (s.filter_rows - 2 * s.padding) as i64;
        let (left, top) = (c as i64 - w / 2, r as i64 - h / 2);
        FaceBox { left, top, right: left + w - 1, bottom: top + h - 1 }
    }

    /// dlib's `fhog_to_image`: from padded-plane cells to the level's pixels, each corner at
    /// the centre of its cell.
    fn cells_to_pixels(&self, rect: FaceBox) -> FaceBox {
        let s = &self.scanner;
        let cell = s.cell_size as i64;
        let map = |p: i64, filter: usize| {
            let p = (p + 1 - (filter as i64 - 1) / 2) * cell + 1;
            p + if p >= 0 { cell / 2 } else { -(cell / 2) }
        };
        FaceBox {
            left: map(rect.left, s.filter_cols),
            top: map(rect.top, s.filter_rows),
            right: map(rect.right, s.filter_cols),
            bottom: map(rect.bottom, s.filter_rows),
        }
    }
}

/// dlib's greedy suppression: walk the candidates best first, keep each one that does not
/// overlap a box already kept (whichever filter found it).
fn suppress_overlaps(candidates: Vec<Detection>, test: OverlapTest) -> Vec<Detection> {
    let mut kept: Vec<Detection> = Vec::new();
    for d in candidates {
        if !kept.iter().any(|k| overlaps(k.face, d.face, test)) {
            kept.push(d);
        }
    }
    kept
}

/// `test_box_overlap::operator()`; note dlib divides by the area of the boxes' bounding box,
/// not of their union.
fn overlaps(a: FaceBox, b: FaceBox, test: OverlapTest) -> bool {
    let area = |r: FaceBox| if r.is_empty() { 0.0 } else { (r.width() * r.height()) as f64 };
    let inner = area(FaceBox {
        left: a.left.max(b.left),
        top: a.top.max(b.top),
        right: a.right.min(b.right),
        bottom: a.bottom.min(b.bottom),
    });
    if inner == 0.0 {
        return false;
    }
    let outer = area(FaceBox {
        left: a.left.min(b.left),
        top: a.top.min(b.top),
        right: a.right.max(b.right),
        bottom: a.bottom.max(b.bottom),
    });
    inner / outer > test.iou || inner / area(a) > test.covered || inner / area(b) > test.covered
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
    if window_width == 0
        || window_height == 0
        || filter_cols > MAX_FILTER_SIDE
        || filter_rows > MAX_FILTER_SIDE
    {
        return Err(r.error(at, format!("detection window {window_width}×{window_height} not supported")));
    }
    let dims = r.i64()?;
    if dims != (filter_rows * filter_cols * PLANES) as i64 {
        return Err(
            r.error(at, format!("{dims} dimensions, the settings imply {filter_rows}×{filter_cols}×31"))
        );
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
    let rows = r.i64()?.unsigned_abs();
    let cols = r.i64()?.unsigned_abs();
    if rows != expected as u64 || cols != 1 {
        return Err(r.error(at, format!("a {rows}×{cols} weight matrix, expected {expected}×1")));
    }
    let mut w = Vec::with_capacity(expected.min(r.remaining() / 2));
    for _ in 0..expected {
        let at = r.position();
        let v = r.f64()?;
        if !v.is_finite() {
            return Err(r.error(at, format!("weight {v} is not finite")));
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

    #[test]
    fn the_embedded_detector_parses() {
        let d = FaceDetector::frontal();
        assert_eq!(d.filters.len(), 5);
        assert_eq!((d.scanner.filter_rows, d.scanner.filter_cols, d.scanner.cell_size), (10, 10, 8));
        assert!(d.filters.iter().all(|f| matches!(f.bank, FilterBank::Separable { .. })));
    }

    /// A deterministic byte generator for the corruption tests.
    fn lcg(seed: &mut u64) -> u64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *seed >> 33
    }

    #[test]
    fn truncated_files_are_errors() {
        let n = FRONTAL.len();
        let cuts = (0..300).chain((300..n).step_by(491)).chain(n - 64..n);
        for cut in cuts {
            assert!(FaceDetector::from_bytes(&FRONTAL[..cut]).is_err(), "prefix {cut} parsed");
        }
        let mut longer = FRONTAL.to_vec();
        longer.push(0);
        assert!(FaceDetector::from_bytes(&longer).is_err());
    }

    #[test]
    fn flipped_and_random_bytes_never_panic() {
        let img = image::RgbImage::from_fn(120, 100, |x, y| image::Rgb([(x * 2) as u8, (y * 2) as u8, 90]));
        let mut seed = 7;
        for i in 0..150 {
            let mut bytes = FRONTAL.to_vec();
            let at = if i < 40 { i * 3 } else { lcg(&mut seed) as usize % bytes.len() };
            bytes[at] ^= 1 << (lcg(&mut seed) % 8);
            if let Ok(d) = FaceDetector::from_bytes(&bytes) {
                if i % 10 == 0 {
                    let _ = d.detect(&img, 0);
                }
            }
        }
        for len in [0, 1, 2, 10, 1000] {
            let bytes: Vec<u8> = (0..len).map(|_| lcg(&mut seed) as u8).collect();
            assert!(FaceDetector::from_bytes(&bytes).is_err());
        }
    }

    #[test]
    fn degenerate_images_find_nothing() {
        let d = FaceDetector::frontal();
        for (w, h) in [(0, 0), (1, 1), (0, 50), (79, 79), (10000, 10), (10, 3000)] {
            let img = image::RgbImage::new(w, h);
            assert!(d.detect(&img, 0).is_empty(), "{w}x{h}");
        }
        assert!(d.detect(&image::RgbImage::new(1, 1), 2).is_empty());
        assert!(d.detect(&image::RgbImage::new(3, 3), 40).is_empty());
    }

    #[test]
    fn blank_and_noise_images_have_no_faces() {
        let d = FaceDetector::frontal();
        let flat = image::RgbImage::from_pixel(200, 160, image::Rgb([90, 140, 200]));
        assert!(d.detect(&flat, 1).is_empty());
        let mut seed = 3;
        let noise = image::RgbImage::from_fn(160, 120, |_, _| {
            let v = lcg(&mut seed);
            image::Rgb([v as u8, (v >> 8) as u8, (v >> 16) as u8])
        });
        assert!(d.detect(&noise, 0).is_empty());
        // A lower threshold returns candidates, best first, without panicking.
        let weak = d.detect_with_threshold(&noise, 0, -3.0);
        assert!(weak.windows(2).all(|p| p[0].score >= p[1].score));
    }

    #[test]
    fn overlap_test_uses_the_bounding_box() {
        let t = OverlapTest { iou: 0.5, covered: 1.0 };
        let a = FaceBox { left: 0, top: 0, right: 9, bottom: 9 };
        let b = FaceBox { left: 3, top: 0, right: 12, bottom: 9 };
        let c = FaceBox { left: 5, top: 5, right: 14, bottom: 14 };
        assert!(overlaps(a, b, t));
        assert!(!overlaps(a, c, t));
        assert!(!overlaps(a, FaceBox { left: 20, top: 20, right: 30, bottom: 30 }, t));
    }
}
