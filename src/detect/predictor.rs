//! dlib's shape predictor (Kazemi & Sullivan's cascade of regression-tree forests): loads
//! dlib's serialised model and places its landmarks in a face box exactly as dlib does.

use glam::Vec2;

use super::predictor_model::{parse, Cascade, Model, Split, Tree};
use super::serialize::{FormatError, Reader};
use super::simd::avx2_dispatch;
use super::types::{FaceBox, GreyImage};

/// A loaded dlib 68-point (or any-point) shape predictor.
/// # Example
/// ```
/// // The 68-point model: `--model`, $YANIMOJI_DLIB_MODEL or Debian's libdlib-data.
/// let path = yanimoji::detect::locate_model(None)?;
/// let predictor = yanimoji::detect::load_predictor(&path)?;
/// let image = image::open(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/detect/render_01_smile.png"))?.to_rgb8();
/// let face = yanimoji::FaceDetector::frontal().detect(&image, 0)[0].face;
/// let points = predictor.predict(&yanimoji::GreyImage::from_rgb(&image), face);
/// assert_eq!(points.len(), 68);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct ShapePredictor {
    model: Model,
    /// The initial shape's points minus their mean, in `f64`, as dlib's similarity fit uses
    /// them every cascade (precomputed: it is the same each time).
    reference_centred: Vec<[f64; 2]>,
    /// Mean squared distance of the initial points from their mean.
    reference_spread: f64,
}

impl ShapePredictor {
    /// Parses a model in dlib's `serialize(shape_predictor)` format (as in
    /// `shape_predictor_68_face_landmarks.dat`), checking everything `predict` relies on:
    /// version 1; a non-empty initial shape of 2 values per part; full binary trees (2^d − 1
    /// splits, 2^d leaves) whose leaves each hold a whole shape; split indices below the
    /// cascade's feature pixel count; one anchor (a valid part) and one delta per feature
    /// pixel, and as many anchor and delta lists as cascades; every number finite, with leaf
    /// sums bounded; nothing after the model. Any damaged, truncated or foreign input is an
    /// error, never a panic, and memory use stays within a small multiple of the input size.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, FormatError> {
        let mut reader = Reader::new(bytes);
        let model = parse(&mut reader)?;
        if reader.remaining() != 0 {
            return Err(reader.error(reader.position(), "unexpected data after the model"));
        }
        let (reference_centred, reference_spread) = centred_points(&model.initial_shape);
        Ok(Self { model, reference_centred, reference_spread })
    }

    /// Number of landmarks each prediction has (68 for dlib's face model).
    #[must_use]
    pub fn parts(&self) -> usize {
        self.model.initial_shape.len() / 2
    }

    /// Places the landmarks in `face` on `image`, as dlib's `shape_predictor::operator()`,
    /// returning dlib's unrounded point positions in pixels (integer coordinates are pixel
    /// centres). dlib's own integer points are `floor(x + 0.5)` of these, computed in `f64`.
    /// Pixels outside the image read as 0; any image and box is accepted.
    #[must_use]
    pub fn predict(&self, image: &GreyImage, face: FaceBox) -> Vec<Vec2> {
        let to_image = BoxTransform::new(face);
        let mut shape = self.model.initial_shape.clone();
        let mut features = vec![0i16; self.model.max_features];
        let mut pixels = vec![0usize; self.model.max_features];
        let mut chosen_leaves = Vec::new();
        for cascade in &self.model.cascades {
            let features = &mut features[..cascade.features.len()];
            self.sample_features(image, &to_image, &shape, cascade, features, &mut pixels);
            chosen_leaves.clear();
            self.leaf_starts(&self.model.trees[cascade.trees.clone()], features, &mut chosen_leaves);
            add_leaves(&mut shape, self.model.leaves.values(), &chosen_leaves);
        }
        shape.chunks_exact(2).map(|p| to_image.output_point(p[0], p[1])).collect()
    }

    /// The feature pixel intensities of one cascade, as dlib's `extract_feature_pixel_values`.
    /// Every position first, then every read: the image is mostly out of cache by now, and
    /// a loop of loads alone keeps many of them in flight.
    fn sample_features(
        &self,
        image: &GreyImage,
        to_image: &BoxTransform,
        shape: &[f32],
        cascade: &Cascade,
        values: &mut [i16],
        at: &mut [usize],
    ) {
        let m = self.similarity_to(shape);
        for (at, pixel) in at.iter_mut().zip(&self.model.features[cascade.features.clone()]) {
            let [dx, dy] = pixel.delta;
            let anchor = 2 * pixel.anchor as usize;
            let x = m[0][0] * dx + m[0][1] * dy + shape[anchor];
            let y = m[1][0] * dx + m[1][1] * dy + shape[anchor + 1];
            let (px, py) = to_image.apply(f64::from(x), f64::from(y));
            *at = pixel_index(image, px, py);
        }
        for (value, &at) in values.iter_mut().zip(&*at) {
            *value = image.pixels.get(at).map_or(0, |&p| i16::from(p));
        }
    }

    /// The 2×2 part of the least-squares similarity transform from the initial shape to
    /// `shape`, rounded to `f32`, as dlib's `find_tform_between_shapes`.
    fn similarity_to(&self, shape: &[f32]) -> [[f32; 2]; 2] {
        let n = self.reference_centred.len();
        if n == 1 || self.reference_spread == 0.0 {
            return [[1.0, 0.0], [0.0, 1.0]];
        }
        let count = n as f64;
        let mut mean = [0.0f64; 2];
        for p in shape.chunks_exact(2) {
            mean[0] += f64::from(p[0]);
            mean[1] += f64::from(p[1]);
        }
        mean = [mean[0] / count, mean[1] / count];
        let mut cov = [[0.0f64; 2]; 2];
        for (p, from) in shape.chunks_exact(2).zip(&self.reference_centred) {
            let to = [f64::from(p[0]) - mean[0], f64::from(p[1]) - mean[1]];
            for (row, t) in cov.iter_mut().zip(to) {
                row[0] += t * from[0];
                row[1] += t * from[1];
            }
        }
        // Umeyama's fit restricted to proper rotations (which dlib's SVD-based
        // `find_similarity_transform` always returns) has the closed form
        // scale·R = [[a, -b], [b, a]] / spread, with a = trace(cov) and b = cov(1,0) - cov(0,1).
        // dlib's SVD reaches the same matrix up to the last bits of f64, which the cast to f32
        // removes.
        let a = (cov[0][0] + cov[1][1]) / count / self.reference_spread;
        let b = (cov[1][0] - cov[0][1]) / count / self.reference_spread;
        [[a as f32, -b as f32], [b as f32, a as f32]]
    }

    /// `leaf_start` of each of `trees`, in order. Trees are walked `WALKS` at a time, level by
    /// level without branches: a split's direction is a coin toss the branch predictor cannot
    /// learn, and independent walks overlap their loads.
    fn leaf_starts(&self, trees: &[Tree], features: &[i16], starts: &mut Vec<usize>) {
        const WALKS: usize = 8;
        let dims = self.model.initial_shape.len();
        let mut groups = trees.chunks_exact(WALKS);
        for group in &mut groups {
            let splits = group[0].splits;
            if !group.iter().all(|t| t.splits == splits) {
                starts.extend(group.iter().map(|tree| self.leaf_start(tree, features)));
                continue;
            }
            let tables: [&[Split]; WALKS] =
                std::array::from_fn(|k| &self.model.splits[group[k].first_split..][..splits]);
            let mut nodes = [0usize; WALKS];
            // Full trees: every walk takes log2(splits + 1) steps to a leaf.
            for _ in 0..(splits + 1).trailing_zeros() {
                for (node, table) in nodes.iter_mut().zip(&tables) {
                    let split = table[*node];
                    let difference = features[split.first as usize] - features[split.second as usize];
                    *node = 2 * *node + 2 - usize::from(difference > split.threshold);
                }
            }
            starts
                .extend(group.iter().zip(nodes).map(|(t, node)| t.first_leaf_value + (node - splits) * dims));
        }
        starts.extend(groups.remainder().iter().map(|tree| self.leaf_start(tree, features)));
    }

    /// Where in `leaves` the values `tree` selects for these features start, as dlib's
    /// `regression_tree::operator()` walks it.
    fn leaf_start(&self, tree: &Tree, features: &[i16]) -> usize {
        let splits = &self.model.splits[tree.first_split..tree.first_split + tree.splits];
        let mut node = 0;
        while let Some(split) = splits.get(node) {
            let difference = features[split.first as usize] - features[split.second as usize];
            node = if difference > split.threshold { 2 * node + 1 } else { 2 * node + 2 };
        }
        tree.first_leaf_value + (node - splits.len()) * self.model.initial_shape.len()
    }
}

avx2_dispatch! {
    /// Adds the leaves starting at `starts` to `shape`, in their order, as dlib's
    /// `current_shape += tree(...)` does tree by tree. Each value still sees the same additions
    /// in the same order, but going through a few dozen trees once per group of values keeps
    /// many leaves' memory loads in flight at once: the leaves do not fit in cache, and waiting
    /// for them is most of the time a prediction takes.
    fn add_leaves(shape: &mut [f32], leaves: &[f32], starts: &[usize]) {
        const TREES_AT_ONCE: usize = 32;
        for group in starts.chunks(TREES_AT_ONCE) {
            add_leaf_group(shape, leaves, group);
        }
    }
}

/// `add_leaves` for one group of trees, sixteen values at a time.
#[inline(always)]
fn add_leaf_group(shape: &mut [f32], leaves: &[f32], starts: &[usize]) {
    const LANES: usize = 16;
    let dims = shape.len();
    let mut offset = 0;
    while offset + LANES <= dims {
        let mut sums = [0.0f32; LANES];
        sums.copy_from_slice(&shape[offset..offset + LANES]);
        for &start in starts {
            if let Some(values) = leaves[start + offset..].first_chunk::<LANES>() {
                for (sum, value) in sums.iter_mut().zip(values) {
                    *sum += value;
                }
            }
        }
        shape[offset..offset + LANES].copy_from_slice(&sums);
        offset += LANES;
    }
    for &start in starts {
        add_to(&mut shape[offset..], &leaves[start + offset..start + dims]);
    }
}

/// `shape += leaf`, element by element (a plain loop the compiler vectorises).
#[inline(always)]
fn add_to(shape: &mut [f32], leaf: &[f32]) {
    for (s, l) in shape.iter_mut().zip(leaf) {
        *s += l;
    }
}

/// The intensity of the pixel nearest `(x, y)` (dlib rounds with `floor(v + 0.5)`), or 0
/// outside the image or for a non-finite position.
#[cfg(test)]
fn intensity_at(image: &GreyImage, x: f64, y: f64) -> u8 {
    image.pixels.get(pixel_index(image, x, y)).copied().unwrap_or(0)
}

/// The index in `image.pixels` of the pixel nearest `(x, y)`, or `usize::MAX` outside the
/// image or for a non-finite position.
fn pixel_index(image: &GreyImage, x: f64, y: f64) -> usize {
    let (Some(column), Some(row)) = (nearest_index(x, image.width), nearest_index(y, image.height)) else {
        return usize::MAX;
    };
    row.checked_mul(image.width).and_then(|start| start.checked_add(column)).unwrap_or(usize::MAX)
}

/// `floor(v + 0.5)` when that lies in `0..size`: then `v + 0.5` is in `[0, size)` and
/// truncation is the floor (cheaper than `floor`, a library call on baseline x86-64). NaN
/// fails both comparisons.
fn nearest_index(v: f64, size: usize) -> Option<usize> {
    let shifted = v + 0.5;
    (shifted >= 0.0 && shifted < size as f64).then_some(shifted as usize)
}

/// dlib's `unnormalizing_tform(rect)`: maps (0,0) to the box's top-left corner and (1,1) to
/// its bottom-right one. dlib builds it from the corners converted to `float`, then works in
/// `f64`; its least-squares fit gives this diagonal map up to the last bits of `f64`.
#[derive(Clone, Copy, Debug)]
struct BoxTransform {
    scale: [f64; 2],
    offset: [f64; 2],
}

impl BoxTransform {
    fn new(face: FaceBox) -> Self {
        let corner = |v: i64| f64::from(v as f32);
        let (left, top) = (corner(face.left), corner(face.top));
        Self { scale: [corner(face.right) - left, corner(face.bottom) - top], offset: [left, top] }
    }

    /// dlib's `m*p + b`, with the zero off-diagonal terms kept so NaN and infinity propagate
    /// as they do there.
    fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        (self.scale[0] * x + 0.0 * y + self.offset[0], 0.0 * x + self.scale[1] * y + self.offset[1])
    }

    /// A final landmark in pixels, as the `f32` nearest dlib's `f64`, nudged by one step
    /// when that rounding would cross a half-integer, so `floor(v + 0.5)` still gives dlib's
    /// integer.
    fn output_point(&self, x: f32, y: f32) -> Vec2 {
        let (px, py) = self.apply(f64::from(x), f64::from(y));
        Vec2::new(f32_rounding_like(px), f32_rounding_like(py))
    }
}

/// The `f32` nearest `value`, or its neighbour when only that one rounds (`floor(v + 0.5)`)
/// to the same integer as `value` does.
fn f32_rounding_like(value: f64) -> f32 {
    let nearest = value as f32;
    let wanted = (value + 0.5).floor();
    let got = (f64::from(nearest) + 0.5).floor();
    if !nearest.is_finite() || got == wanted {
        nearest
    } else {
        step_f32(nearest, got < wanted)
    }
}

/// The next `f32` after a finite `value`, upwards or downwards.
fn step_f32(value: f32, up: bool) -> f32 {
    if value == 0.0 {
        let tiny = f32::from_bits(1);
        return if up { tiny } else { -tiny };
    }
    let away_from_zero = (value > 0.0) == up;
    let bits = value.to_bits();
    f32::from_bits(if away_from_zero { bits + 1 } else { bits - 1 })
}

/// A shape's points minus their mean, and their mean squared distance from it, in `f64` as
/// dlib's `find_similarity_transform` computes them.
fn centred_points(shape: &[f32]) -> (Vec<[f64; 2]>, f64) {
    let count = (shape.len() / 2) as f64;
    let mut mean = [0.0f64; 2];
    for p in shape.chunks_exact(2) {
        mean[0] += f64::from(p[0]);
        mean[1] += f64::from(p[1]);
    }
    mean = [mean[0] / count, mean[1] / count];
    let centred: Vec<[f64; 2]> =
        shape.chunks_exact(2).map(|p| [f64::from(p[0]) - mean[0], f64::from(p[1]) - mean[1]]).collect();
    let spread = centred.iter().map(|[x, y]| x * x + y * y).sum::<f64>() / count;
    (centred, spread)
}

#[cfg(test)]
mod tests {
    use super::super::simd;
    use super::*;

    /// Writes dlib's compact integer: a control byte (bit 7 negative, low bits byte count),
    /// then the magnitude's bytes, least significant first.
    fn put_int(out: &mut Vec<u8>, value: i64) {
        let magnitude = value.unsigned_abs();
        let bytes = (magnitude.max(1).ilog2() / 8 + 1) as usize;
        out.push(bytes as u8 | if value < 0 { 0x80 } else { 0 });
        out.extend_from_slice(&magnitude.to_le_bytes()[..bytes]);
    }

    /// Writes a float as dlib does: integer mantissa, then the power of two.
    fn put_float(out: &mut Vec<u8>, value: f32) {
        let bits = value.to_bits();
        let (exponent, fraction) = (i64::from((bits >> 23) & 0xFF), i64::from(bits & 0x7F_FFFF));
        let (mantissa, power) = match exponent {
            0 => (fraction, -149),
            0xFF if fraction != 0 => (0, 32002),
            0xFF => (0, if value > 0.0 { 32000 } else { 32001 }),
            _ => (fraction | 0x80_0000, exponent - 150),
        };
        put_int(out, if value < 0.0 { -mantissa } else { mantissa });
        put_int(out, power);
    }

    fn put_column(out: &mut Vec<u8>, values: &[f32]) {
        put_int(out, -(values.len() as i64));
        put_int(out, -1);
        for &v in values {
            put_float(out, v);
        }
    }

    #[derive(Clone)]
    struct TestTree {
        splits: Vec<(u64, u64, f32)>,
        leaves: Vec<Vec<f32>>,
    }

    #[derive(Clone)]
    struct TestCascade {
        trees: Vec<TestTree>,
        anchors: Vec<u64>,
        deltas: Vec<[f32; 2]>,
    }

    #[derive(Clone)]
    struct TestModel {
        version: i64,
        initial: Vec<f32>,
        cascades: Vec<TestCascade>,
    }

    impl TestModel {
        /// The layout of dlib's `serialize(shape_predictor)`.
        fn to_bytes(&self) -> Vec<u8> {
            let mut out = Vec::new();
            put_int(&mut out, self.version);
            put_column(&mut out, &self.initial);
            put_int(&mut out, self.cascades.len() as i64);
            for cascade in &self.cascades {
                put_int(&mut out, cascade.trees.len() as i64);
                for tree in &cascade.trees {
                    put_int(&mut out, tree.splits.len() as i64);
                    for &(first, second, threshold) in &tree.splits {
                        put_int(&mut out, first as i64);
                        put_int(&mut out, second as i64);
                        put_float(&mut out, threshold);
                    }
                    put_int(&mut out, tree.leaves.len() as i64);
                    for leaf in &tree.leaves {
                        put_column(&mut out, leaf);
                    }
                }
            }
            put_int(&mut out, self.cascades.len() as i64);
            for cascade in &self.cascades {
                put_int(&mut out, cascade.anchors.len() as i64);
                for &anchor in &cascade.anchors {
                    put_int(&mut out, anchor as i64);
                }
            }
            put_int(&mut out, self.cascades.len() as i64);
            for cascade in &self.cascades {
                put_int(&mut out, cascade.deltas.len() as i64);
                for &[x, y] in &cascade.deltas {
                    put_float(&mut out, x);
                    put_float(&mut out, y);
                }
            }
            out
        }

        fn load(&self) -> ShapePredictor {
            ShapePredictor::from_bytes(&self.to_bytes()).expect("test model loads")
        }
    }

    /// Two parts at (0.25, 0.25) and (0.75, 0.75); one cascade whose features sit on the
    /// two parts, and one depth-1 tree: part 0 moves right when feature 0 is brighter than
    /// feature 1 by more than 10, else down.
    fn two_part_model() -> TestModel {
        TestModel {
            version: 1,
            initial: vec![0.25, 0.25, 0.75, 0.75],
            cascades: vec![TestCascade {
                trees: vec![TestTree {
                    splits: vec![(0, 1, 10.0)],
                    leaves: vec![vec![0.1, 0.0, 0.0, 0.0], vec![0.0, 0.1, 0.0, 0.0]],
                }],
                anchors: vec![0, 1],
                deltas: vec![[0.0, 0.0], [0.0, 0.0]],
            }],
        }
    }

    /// A larger model: three parts, two cascades, depth-2 trees, features off the parts.
    fn richer_model() -> TestModel {
        let leaf = |k: f32| (0..6).map(|i| 0.01 * k - 0.003 * i as f32).collect::<Vec<f32>>();
        let tree = |t: f32| TestTree {
            splits: vec![(0, 1, 3.5 * t), (2, 1, -1.0), (1, 2, 0.25)],
            leaves: vec![leaf(1.0 + t), leaf(-2.0), leaf(0.5 * t), leaf(3.0)],
        };
        let cascade = |t: f32| TestCascade {
            trees: vec![tree(t), tree(t + 1.0)],
            anchors: vec![0, 2, 1],
            deltas: vec![[0.05, -0.1], [-0.2, 0.0], [0.125, 0.3]],
        };
        TestModel {
            version: 1,
            initial: vec![0.2, 0.3, 0.8, 0.3, 0.5, 0.8],
            cascades: vec![cascade(0.0), cascade(1.0)],
        }
    }

    fn black(width: usize, height: usize) -> GreyImage {
        GreyImage { width, height, pixels: vec![0; width * height] }
    }

    fn set(image: &mut GreyImage, x: usize, y: usize, value: u8) {
        image.pixels[y * image.width + x] = value;
    }

    fn square(size: i64) -> FaceBox {
        FaceBox { left: 0, top: 0, right: size, bottom: size }
    }

    fn assert_points(actual: &[Vec2], expected: &[(f32, f32)]) {
        assert_eq!(actual.len(), expected.len());
        for (a, &(x, y)) in actual.iter().zip(expected) {
            assert!((a.x - x).abs() < 1e-4 && (a.y - y).abs() < 1e-4, "{a} vs ({x}, {y})");
        }
    }

    #[test]
    fn without_trees_the_initial_shape_spans_the_box() {
        let model = TestModel { version: 1, initial: vec![0.0, 0.0, 1.0, 1.0, 0.5, 0.25], cascades: vec![] };
        let predictor = model.load();
        assert_eq!(predictor.parts(), 3);
        // dlib maps (0,0) to the top-left pixel and (1,1) to the bottom-right one (inclusive).
        let face = FaceBox { left: 10, top: 20, right: 110, bottom: 220 };
        assert_points(&predictor.predict(&black(4, 4), face), &[(10.0, 20.0), (110.0, 220.0), (60.0, 70.0)]);
    }

    #[test]
    fn splits_compare_feature_pixels_at_the_parts() {
        let predictor = two_part_model().load();
        let mut image = black(101, 101);
        assert_points(&predictor.predict(&image, square(100)), &[(25.0, 35.0), (75.0, 75.0)]);
        set(&mut image, 25, 25, 200);
        assert_points(&predictor.predict(&image, square(100)), &[(35.0, 25.0), (75.0, 75.0)]);
        // A brighter second feature makes the difference negative: right child again.
        set(&mut image, 75, 75, 255);
        assert_points(&predictor.predict(&image, square(100)), &[(25.0, 35.0), (75.0, 75.0)]);
    }

    #[test]
    fn feature_positions_round_half_up_to_the_nearest_pixel() {
        let mut model = two_part_model();
        let mut image = black(101, 101);
        set(&mut image, 25, 25, 200);
        // 0.25 + 0.0045 maps to x = 25.45: still pixel 25.
        model.cascades[0].deltas[0] = [0.0045, 0.0];
        assert_eq!(model.load().predict(&image, square(100))[0], Vec2::new(35.0, 25.0));
        // 25.55 rounds to pixel 26, which is black.
        model.cascades[0].deltas[0] = [0.0055, 0.0];
        assert_eq!(model.load().predict(&image, square(100))[0], Vec2::new(25.0, 35.0));
    }

    #[test]
    fn deeper_trees_go_left_on_greater_and_index_leaves_after_the_splits() {
        let mut model = two_part_model();
        let leaf = |k: f32| vec![k, 0.0, 0.0, 0.0];
        model.cascades[0].trees[0] = TestTree {
            // Root: f0 - f1 > 100 goes to node 1, else node 2; node 2: f1 - f0 > -300 goes to
            // node 5 (leaf 2).
            splits: vec![(0, 1, 100.0), (0, 1, 0.0), (1, 0, -300.0)],
            leaves: vec![leaf(0.01), leaf(0.02), leaf(0.03), leaf(0.04)],
        };
        let predictor = model.load();
        assert_eq!(predictor.predict(&black(101, 101), square(100))[0], Vec2::new(28.0, 25.0));
        let mut image = black(101, 101);
        set(&mut image, 25, 25, 250);
        // f0 - f1 = 250 > 100: node 1, then 250 > 0: node 3, leaf 0.
        assert_eq!(predictor.predict(&image, square(100))[0], Vec2::new(26.0, 25.0));
    }

    #[test]
    fn similarity_recovers_rotation_and_scale() {
        let model =
            TestModel { version: 1, initial: vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0], cascades: vec![] };
        let predictor = model.load();
        // Rotated by 90° and doubled, then moved: (x, y) → (3 - 2y, 1 + 2x).
        let moved: Vec<f32> = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
            .iter()
            .flat_map(|&(x, y): &(f32, f32)| [3.0 - 2.0 * y, 1.0 + 2.0 * x])
            .collect();
        let m = predictor.similarity_to(&moved);
        let expected = [[0.0, -2.0], [2.0, 0.0]];
        for (row, want) in m.iter().zip(expected) {
            for (v, w) in row.iter().zip(want) {
                assert!((v - w).abs() < 1e-6, "{m:?}");
            }
        }
        assert_eq!(predictor.similarity_to(&predictor.model.initial_shape), [[1.0, 0.0], [0.0, 1.0]]);
    }

    #[test]
    fn leaves_add_up_the_same_on_avx2_and_baseline() {
        // 68 parts, as dlib's model: whole 16-value groups and a tail.
        let dims = 136;
        let leaves: Vec<f32> = (0..dims * 50).map(|i| ((i * 7919) % 2001) as f32 * 1e-4 - 0.1).collect();
        let starts: Vec<usize> = (0..45).map(|t| (t * 13) % 50 * dims).collect();
        let start: Vec<f32> = (0..dims).map(|i| i as f32 * 0.01).collect();
        let mut tree_by_tree = start.clone();
        for &s in &starts {
            add_to(&mut tree_by_tree, &leaves[s..s + dims]);
        }
        for avx2 in [false, true] {
            let mut shape = start.clone();
            simd::with_avx2(avx2, || add_leaves(&mut shape, &leaves, &starts));
            assert!(shape.iter().zip(&tree_by_tree).all(|(a, b)| a.to_bits() == b.to_bits()), "avx2 {avx2}");
        }
    }

    #[test]
    fn box_corners_go_through_f32_as_in_dlib() {
        let t = BoxTransform::new(FaceBox { left: -5, top: 7, right: 15, bottom: 8 });
        assert_eq!(t.apply(0.0, 0.0), (-5.0, 7.0));
        assert_eq!(t.apply(1.0, 1.0), (15.0, 8.0));
        // 2^24 + 1 is not a float: dlib's corner is 2^24.
        let t = BoxTransform::new(FaceBox { left: (1 << 24) + 1, top: 0, right: (1 << 24) + 1, bottom: 0 });
        assert_eq!(t.apply(0.0, 0.0).0, 16_777_216.0);
    }

    #[test]
    fn output_rounds_to_dlibs_integer() {
        for value in
            [2.4999999999, 2.5, 2.5000000001, -2.5000000001, -2.5, -2.4999999999, 0.0, 1e-30, -0.4999999999]
        {
            let f = f32_rounding_like(value);
            assert_eq!((f64::from(f) + 0.5).floor(), (value + 0.5).floor(), "{value}");
            assert!((f64::from(f) - value).abs() < 1e-6);
        }
        assert_eq!(step_f32(0.0, true), f32::from_bits(1));
        assert_eq!(step_f32(-1.0, true), -0.99999994);
    }

    #[test]
    fn pixels_outside_the_image_read_as_zero() {
        let mut image = black(3, 2);
        set(&mut image, 2, 1, 9);
        assert_eq!(intensity_at(&image, 2.4, 0.6), 9);
        assert_eq!(intensity_at(&image, 2.5, 1.0), 0);
        assert_eq!(intensity_at(&image, -0.6, 0.0), 0);
        assert_eq!(intensity_at(&image, -0.5, 0.0), 0);
        assert_eq!(intensity_at(&image, f64::NAN, 0.0), 0);
        assert_eq!(intensity_at(&image, 0.0, f64::INFINITY), 0);
        assert_eq!(intensity_at(&image, -0.5000001, 0.0), 0);
        assert_eq!(intensity_at(&image, 2.4999999, 1.4999999), 9);
        assert_eq!(nearest_index(-0.5, 1), Some(0));
        assert_eq!(nearest_index(0.4999, 1), Some(0));
        assert_eq!(nearest_index(0.5, 1), None);
        // A pixel buffer shorter than width × height is read as zeros past its end.
        let short = GreyImage { width: 3, height: 2, pixels: vec![4] };
        assert_eq!((intensity_at(&short, 0.0, 0.0), intensity_at(&short, 2.0, 1.0)), (4, 0));
    }

    #[test]
    fn any_image_and_box_gives_finite_points() {
        let predictor = richer_model().load();
        let images = [
            black(0, 0),
            black(1, 1),
            black(7, 3),
            GreyImage { width: 50, height: 50, pixels: vec![200; 10] },
        ];
        let boxes = [
            square(100),
            FaceBox { left: 10, top: 10, right: 10, bottom: 10 },
            FaceBox { left: 30, top: 40, right: 5, bottom: 2 },
            FaceBox { left: i64::MIN, top: i64::MIN, right: i64::MAX, bottom: i64::MAX },
            FaceBox { left: i64::MAX, top: i64::MAX, right: i64::MIN, bottom: i64::MIN },
            FaceBox { left: 1 << 40, top: -(1 << 40), right: (1 << 40) + 100, bottom: -(1 << 40) + 100 },
        ];
        for image in &images {
            for &face in &boxes {
                let points = predictor.predict(image, face);
                assert_eq!(points.len(), 3);
                assert!(points.iter().all(|p| p.is_finite()), "{face:?}: {points:?}");
            }
        }
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = richer_model().to_bytes();
        assert!(ShapePredictor::from_bytes(&bytes).is_ok());
        for end in 0..bytes.len() {
            assert!(ShapePredictor::from_bytes(&bytes[..end]).is_err(), "prefix of {end} bytes");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(ShapePredictor::from_bytes(&longer).is_err());
    }

    #[test]
    fn every_bit_flip_is_an_error_or_a_safe_model() {
        let bytes = richer_model().to_bytes();
        let mut image = black(40, 30);
        image.pixels.iter_mut().enumerate().for_each(|(i, p)| *p = (i * 37 % 256) as u8);
        for i in 0..bytes.len() {
            for bit in 0..8 {
                let mut damaged = bytes.clone();
                damaged[i] ^= 1 << bit;
                if let Ok(model) = ShapePredictor::from_bytes(&damaged) {
                    let points = model.predict(&image, FaceBox { left: 3, top: 2, right: 35, bottom: 27 });
                    assert!(points.iter().all(|p| p.is_finite()), "byte {i} bit {bit}");
                }
            }
        }
    }

    #[test]
    fn random_bytes_do_not_panic() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        for length in 0..600 {
            let bytes: Vec<u8> = (0..length)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    (state >> 24) as u8
                })
                .collect();
            let _ = ShapePredictor::from_bytes(&bytes);
        }
        assert!(ShapePredictor::from_bytes(&[]).is_err());
    }

    fn rejects(model: &TestModel) -> String {
        ShapePredictor::from_bytes(&model.to_bytes()).expect_err("invalid model accepted").problem
    }

    #[test]
    fn inconsistent_models_are_rejected() {
        let good = richer_model();
        let mut m = good.clone();
        m.version = 2;
        assert!(rejects(&m).contains("version"));
        let mut m = good.clone();
        m.initial.push(0.5);
        assert!(rejects(&m).contains("2 per part"));
        let mut m = good.clone();
        m.initial.clear();
        assert!(rejects(&m).contains("2 per part"));
        let mut m = good.clone();
        m.cascades[1].trees[0].leaves[2].pop();
        assert!(rejects(&m).contains("leaf has 5 values"));
        let mut m = good.clone();
        m.cascades[0].trees[1].leaves.pop();
        assert!(rejects(&m).contains("not a full tree"));
        let mut m = good.clone();
        m.cascades[0].trees[1].splits.truncate(2);
        m.cascades[0].trees[1].leaves.truncate(3);
        assert!(rejects(&m).contains("not a full tree"));
        let mut m = good.clone();
        m.cascades[1].trees[1].splits[2].1 = 3;
        assert!(rejects(&m).contains("its splits use 4"));
        let mut m = good.clone();
        m.cascades[0].anchors[1] = 3;
        assert!(rejects(&m).contains("not one of the 3 parts"));
        let mut m = good.clone();
        m.cascades[0].deltas.pop();
        assert!(rejects(&m).contains("2 deltas for 3 anchors"));
        let mut m = good.clone();
        m.cascades[1].trees[0].leaves[0][4] = f32::NAN;
        assert!(rejects(&m).contains("leaf value is NaN"));
        let mut m = good.clone();
        m.cascades[1].deltas[0][1] = f32::INFINITY;
        assert!(rejects(&m).contains("inf"));
        let mut m = good.clone();
        m.cascades[1].trees[1].leaves[3][0] = 1e30;
        assert!(rejects(&m).contains("add up to"));
    }

    #[test]
    fn mismatched_list_counts_are_rejected() {
        let bytes = richer_model().to_bytes();
        let deltas_start = bytes.len() - {
            let mut tail = Vec::new();
            put_int(&mut tail, 2);
            for cascade in &richer_model().cascades {
                put_int(&mut tail, cascade.deltas.len() as i64);
                for &[x, y] in &cascade.deltas {
                    put_float(&mut tail, x);
                    put_float(&mut tail, y);
                }
            }
            tail.len()
        };
        // The deltas list's cascade count, 2 (bytes 01 02), changed to 1.
        assert_eq!(&bytes[deltas_start..deltas_start + 2], &[1, 2]);
        let mut damaged = bytes.clone();
        damaged[deltas_start + 1] = 1;
        let error = ShapePredictor::from_bytes(&damaged).unwrap_err();
        assert_eq!(error.offset, deltas_start);
        assert!(error.problem.contains("1 delta lists for 2 cascades"), "{error}");
    }
}
