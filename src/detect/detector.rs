//! dlib's frontal face detector (`get_frontal_face_detector()`, an
//! `object_detector<scan_fhog_pyramid<pyramid_down<6>>>`) in Rust: fHOG filters slid over an
//! image pyramid, with dlib's thresholds, box mapping and non-maximum suppression, so the
//! output equals Python's `detector.run(img, upsample, adjust_threshold)` bit for bit.

use rayon::prelude::*;

use super::fhog;
use super::filters::{self, FilterBank, Saliency, Scratch};
use super::model::{self, Model, OverlapTest};
use super::pyramid::{self, Planar};
use super::serialize::FormatError;
use super::types::{Detection, FaceBox};

/// dlib's detector, serialised by `tools/export_dlib_detector.py` (Boost Software License).
const FRONTAL: &[u8] = include_bytes!("frontal_face_detector.dat");

/// Upsampling stops (and `detect` finds nothing) past this many pixels, about 400 MB of RGB.
const MAX_UPSAMPLED_PIXELS: usize = 1 << 27;

/// A window found on one pyramid level: its filter score and its box in the image.
type Candidate = (f32, FaceBox);

/// A face detector: dlib's HOG filters plus the settings to run them.
/// # Example
/// ```
/// let image = image::open(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/detect/render_01_smile.png"))?.to_rgb8();
/// let faces = yanimoji::FaceDetector::frontal().detect(&image, 0);
/// assert_eq!(faces.len(), 1);
/// assert!(faces[0].face.width() > 50 && faces[0].score > 0.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct FaceDetector {
    model: Model,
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
    /// writes). Everything is checked (versions, sizes, finite numbers, no trailing bytes), so
    /// a detector that reads can run on any image.
    ///
    /// # Errors
    /// A [`FormatError`] naming the byte offset of the first thing that is wrong.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, FormatError> {
        let model = model::read_model(bytes)?;
        // Built once per process; here rather than in the first detection.
        fhog::orientation_table();
        Ok(Self { model })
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

    /// dlib's `object_detector::operator()`: every filter over every pyramid level, each
    /// filter's candidates sorted by score, all of them sorted again, then greedy non-maximum
    /// suppression across all filters.
    fn run(&self, img: &Planar, adjust: f64) -> Vec<Detection> {
        let s = &self.model.scanner;
        let levels =
            pyramid::level_count(img.width, img.height, s.min_level_width, s.min_level_height, s.max_levels);
        let smaller = smaller_levels(img, levels);
        let image = |level: usize| if level == 0 { img } else { &smaller[level - 1] };
        // Levels are independent from here on and joined in level order, so the output is the
        // same on any number of threads.
        let at_level = |level: usize| self.level_candidates(image(level), level, adjust);
        let per_level: Vec<Vec<Vec<Candidate>>> = if rayon::current_num_threads() > 1 {
            (0..levels).into_par_iter().map(at_level).collect()
        } else {
            // On one thread, stay on the caller's rather than hand the work to a pool thread.
            (0..levels).map(at_level).collect()
        };
        let filters = &self.model.filters;
        let mut candidates = Vec::new();
        for (index, filter) in filters.iter().enumerate() {
            let mut found: Vec<Candidate> = per_level.iter().flat_map(|l| l[index].iter().copied()).collect();
            // dlib sorts with std::sort (unstable); exact ties between scores are vanishingly
            // rare, and a stable sort keeps them in scan order.
            found.sort_by(|a, b| b.0.total_cmp(&a.0));
            let detection = |(score, face): Candidate| Detection {
                face,
                score: f64::from(score) - filter.threshold,
                filter: index,
            };
            candidates.extend(found.into_iter().map(detection));
        }
        if filters.len() > 1 {
            candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
        }
        suppress_overlaps(candidates, self.model.overlap)
    }

    /// Every filter's candidates on one pyramid level: its fHOG, each filter's scores, and
    /// the windows scoring at least the filter's threshold plus `adjust`.
    fn level_candidates(&self, image: &Planar, level: usize, adjust: f64) -> Vec<Vec<Candidate>> {
        let (s, filters) = (&self.model.scanner, &self.model.filters);
        let feats = fhog::extract(image, s.cell_size, s.filter_rows, s.filter_cols);
        let banks: Vec<&FilterBank> = filters.iter().map(|f| &f.bank).collect();
        let mut scores = vec![Saliency::default(); filters.len()];
        filters::saliencies(&banks, &feats, &mut scores, &mut Scratch::default());
        filters
            .iter()
            .zip(&scores)
            .map(|(filter, scores)| self.scan(scores, level, filter.threshold + adjust))
            .collect()
    }

    /// Every position of the scores' area (dlib's scan order) scoring at least `threshold`,
    /// with its window's box in the image.
    fn scan(&self, scores: &Saliency, level: usize, threshold: f64) -> Vec<Candidate> {
        let Some(area) = scores.area else { return Vec::new() };
        let mut found = Vec::new();
        for r in area.top..=area.bottom {
            for c in area.left..=area.right {
                let score = scores.at(area, r, c);
                if f64::from(score) >= threshold {
                    found.push((score, pyramid::rect_up6(self.cells_to_pixels(self.window_at(c, r)), level)));
                }
            }
        }
        found
    }

    /// dlib's `centered_rect(point(c, r), w, h)` for the detection box (filter minus padding).
    fn window_at(&self, c: usize, r: usize) -> FaceBox {
        let s = &self.model.scanner;
        let w = (s.filter_cols - 2 * s.padding) as i64;
        let h = (s.filter_rows - 2 * s.padding) as i64;
        let (left, top) = (c as i64 - w / 2, r as i64 - h / 2);
        FaceBox { left, top, right: left + w - 1, bottom: top + h - 1 }
    }

    /// dlib's `fhog_to_image`: from padded-plane cells to the level's pixels, each corner at
    /// the centre of its cell.
    fn cells_to_pixels(&self, rect: FaceBox) -> FaceBox {
        let s = &self.model.scanner;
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

/// Pyramid levels 1.., each `pyramid_down<6>` of the one before.
fn smaller_levels(img: &Planar, levels: usize) -> Vec<Planar> {
    let mut smaller: Vec<Planar> = Vec::with_capacity(levels.saturating_sub(1));
    for _ in 1..levels {
        let next = pyramid::pyramid_down6(smaller.last().unwrap_or(img));
        smaller.push(next);
    }
    smaller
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

#[cfg(test)]
mod tests {
    use super::super::simd;
    use super::*;

    /// A deterministic pixel generator.
    fn lcg(seed: &mut u64) -> u64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *seed >> 33
    }

    /// Every intermediate (pyramid levels, fHOG planes, filter scores) and the detections, as
    /// bits, for one image at one upsampling.
    fn everything(d: &FaceDetector, image: &image::RgbImage, upsample: u32) -> Vec<u64> {
        let s = &d.model.scanner;
        let mut img =
            Planar::from_interleaved(image.width() as usize, image.height() as usize, image.as_raw());
        for _ in 0..upsample {
            img = pyramid::pyramid_up2(&img);
        }
        let levels =
            pyramid::level_count(img.width, img.height, s.min_level_width, s.min_level_height, s.max_levels);
        let smaller = smaller_levels(&img, levels);
        let mut bits = Vec::new();
        for level in std::iter::once(&img).chain(&smaller) {
            bits.extend(level.channels.iter().flatten().map(|&v| u64::from(v)));
            let feats = fhog::extract(level, s.cell_size, s.filter_rows, s.filter_cols);
            bits.extend(feats.planes.iter().map(|v| u64::from(v.to_bits())));
            let banks: Vec<&FilterBank> = d.model.filters.iter().map(|f| &f.bank).collect();
            let mut scores = vec![Saliency::default(); banks.len()];
            filters::saliencies(&banks, &feats, &mut scores, &mut Scratch::default());
            for area in scores.iter().filter_map(|s| s.area.map(|a| (s, a))) {
                let (scores, a) = area;
                for r in a.top..=a.bottom {
                    bits.extend((a.left..=a.right).map(|c| u64::from(scores.at(a, r, c).to_bits())));
                }
            }
        }
        for found in d.detect_with_threshold(image, upsample, -1.0) {
            let f = found.face;
            bits.extend([f.left, f.top, f.right, f.bottom].map(|v| v as u64));
            bits.extend([found.score.to_bits(), found.filter as u64]);
        }
        bits
    }

    #[test]
    fn the_avx2_and_baseline_builds_agree_bit_for_bit() {
        let d = FaceDetector::frontal();
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/detect/render_01_smile.png");
        let render = image::open(path).unwrap().to_rgb8();
        let mut seed = 5;
        // Odd sizes leave tails past every vector loop.
        let noise = image::RgbImage::from_fn(203, 157, |_, _| {
            let v = lcg(&mut seed);
            image::Rgb([v as u8, (v >> 8) as u8, (v >> 16) as u8])
        });
        for (image, upsample) in [(&render, 0), (&render, 1), (&noise, 1)] {
            let baseline = simd::with_avx2(false, || everything(&d, image, upsample));
            let avx2 = simd::with_avx2(true, || everything(&d, image, upsample));
            assert!(baseline == avx2, "upsample {upsample}");
        }
    }

    #[test]
    fn the_embedded_detector_parses() {
        assert_eq!(FaceDetector::frontal().model.filters.len(), 5);
    }

    #[test]
    fn damaged_detectors_are_errors_or_still_run() {
        let img = image::RgbImage::from_fn(120, 100, |x, y| image::Rgb([(x * 2) as u8, (y * 2) as u8, 90]));
        assert!(FaceDetector::from_bytes(&FRONTAL[..FRONTAL.len() / 2]).is_err());
        let mut seed = 11;
        for _ in 0..12 {
            let mut bytes = FRONTAL.to_vec();
            let at = lcg(&mut seed) as usize % bytes.len();
            bytes[at] ^= 1 << (lcg(&mut seed) % 8);
            if let Ok(d) = FaceDetector::from_bytes(&bytes) {
                let _ = d.detect_with_threshold(&img, 0, -2.0);
            }
        }
    }

    #[test]
    fn degenerate_images_find_nothing() {
        let d = FaceDetector::frontal();
        for (w, h) in [(0, 0), (1, 1), (0, 50), (50, 0), (19, 300), (79, 79), (10000, 10), (10, 3000)] {
            let img = image::RgbImage::new(w, h);
            assert!(d.detect(&img, 0).is_empty(), "{w}x{h}");
            assert!(d.detect_with_threshold(&img, 1, -10.0).iter().all(|x| x.score.is_finite()), "{w}x{h}");
        }
        assert!(d.detect(&image::RgbImage::new(1, 1), 3).is_empty());
        // Upsampling far past any sensible size finds nothing instead of exhausting memory.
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
        // A lower threshold returns candidates, best first, none overlapping another.
        let weak = d.detect_with_threshold(&noise, 0, -3.0);
        assert!(!weak.is_empty());
        assert!(weak.windows(2).all(|p| p[0].score >= p[1].score));
        let test = d.model.overlap;
        for (i, a) in weak.iter().enumerate() {
            assert!(weak[i + 1..].iter().all(|b| !overlaps(a.face, b.face, test)));
            assert!(a.filter < 5 && a.score >= -3.0 && !a.face.is_empty());
        }
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let d = FaceDetector::frontal();
        let mut seed = 5;
        let img = image::RgbImage::from_fn(230, 170, |x, y| {
            let v = lcg(&mut seed) as u8 / 4;
            image::Rgb([(x as u8).wrapping_add(v), (y as u8).wrapping_mul(3), v])
        });
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = one.install(|| d.detect_with_threshold(&img, 0, -2.0));
        let b = two.install(|| d.detect_with_threshold(&img, 0, -2.0));
        assert!(!a.is_empty());
        assert_eq!(a, b);
    }

    #[test]
    fn boxes_map_to_the_image_as_dlib_maps_them() {
        let d = FaceDetector::frontal();
        // Level 0, the window centred on plane cell (50, 40): dlib's smallest box, 73 pixels.
        let b = pyramid::rect_up6(d.cells_to_pixels(d.window_at(50, 40)), 0);
        assert_eq!(b, FaceBox { left: 341, top: 261, right: 413, bottom: 333 });
        // One level up the pyramid, 6/5 larger.
        let up = pyramid::rect_up6(d.cells_to_pixels(d.window_at(50, 40)), 1);
        assert_eq!(up, FaceBox { left: 410, top: 314, right: 496, bottom: 400 });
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
