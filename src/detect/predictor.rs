//! dlib's shape predictor (Kazemi & Sullivan's cascade of regression-tree forests): loads
//! dlib's serialised model and places its landmarks in a face box exactly as dlib does.

use glam::Vec2;

use super::serialize::{FormatError, Reader};
use super::types::{FaceBox, GreyImage};

/// The only model version dlib writes (dlib/image_processing/shape_predictor.h, `deserialize`).
const MODEL_VERSION: i32 = 1;

/// Largest total a shape coordinate may reach (initial value plus the largest leaf of every
/// tree), in box units. Real models stay near 0–1; the bound keeps every sum, and the mapping
/// into pixels of any `i64` box, finite in `f32`.
const SHAPE_LIMIT: f64 = 1e15;

/// One split node: go left when `feature[first] - feature[second] > threshold`.
#[derive(Clone, Copy, Debug)]
struct Split {
    first: u32,
    second: u32,
    threshold: f32,
}

/// A complete binary tree: its splits in breadth-first order in `ShapePredictor::splits`, its
/// `splits + 1` leaves (each a whole shape update) in `ShapePredictor::leaves`.
#[derive(Clone, Copy, Debug)]
struct Tree {
    first_split: usize,
    splits: usize,
    first_leaf_value: usize,
}

/// One level of the cascade: its trees and the feature pixels they compare.
#[derive(Clone, Debug)]
struct Cascade {
    trees: std::ops::Range<usize>,
    features: std::ops::Range<usize>,
}

/// A feature pixel, placed relative to one landmark of the current shape.
#[derive(Clone, Copy, Debug)]
struct FeaturePixel {
    anchor: usize,
    delta: [f32; 2],
}

/// A loaded dlib 68-point (or any-point) shape predictor.
#[derive(Clone, Debug)]
pub struct ShapePredictor {
    initial_shape: Vec<f32>,
    /// The initial shape's points minus their mean, in `f64`, as dlib's similarity fit uses
    /// them every cascade (precomputed: it is the same each time).
    reference_centred: Vec<[f64; 2]>,
    /// Mean squared distance of the initial points from their mean.
    reference_spread: f64,
    cascades: Vec<Cascade>,
    trees: Vec<Tree>,
    splits: Vec<Split>,
    /// Every leaf of every tree, each `initial_shape.len()` values, one after another.
    leaves: Vec<f32>,
    features: Vec<FeaturePixel>,
    /// The most features any cascade uses (the size of the per-call feature buffer).
    max_features: usize,
}

impl ShapePredictor {
    /// Parses a model in dlib's `serialize(shape_predictor)` format (as in
    /// `shape_predictor_68_face_landmarks.dat`), checking everything `predict` relies on:
    /// any damaged, truncated or foreign input is an error, never a panic.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, FormatError> {
        let mut reader = Reader::new(bytes);
        let model = ModelParser::new(&mut reader).parse()?;
        if reader.remaining() != 0 {
            return Err(reader.error(reader.position(), "unexpected data after the model"));
        }
        Ok(model)
    }

    /// Number of landmarks each prediction has (68 for dlib's face model).
    #[must_use]
    pub fn parts(&self) -> usize {
        self.initial_shape.len() / 2
    }

    /// Places the landmarks in `face` on `image`, as dlib's `shape_predictor::operator()`,
    /// returning dlib's unrounded point positions in pixels (integer coordinates are pixel
    /// centres). dlib's own integer points are `floor(x + 0.5)` of these, computed in `f64`.
    /// Pixels outside the image read as 0; any image and box is accepted.
    #[must_use]
    pub fn predict(&self, image: &GreyImage, face: FaceBox) -> Vec<Vec2> {
        let to_image = BoxTransform::new(face);
        let mut shape = self.initial_shape.clone();
        let mut features = vec![0.0f32; self.max_features];
        let mut chosen_leaves = Vec::new();
        for cascade in &self.cascades {
            let features = &mut features[..cascade.features.len()];
            self.sample_features(image, &to_image, &shape, cascade, features);
            chosen_leaves.clear();
            let trees = &self.trees[cascade.trees.clone()];
            chosen_leaves.extend(trees.iter().map(|tree| self.leaf_start(tree, features)));
            add_leaves(&mut shape, &self.leaves, &chosen_leaves);
        }
        shape.chunks_exact(2).map(|p| to_image.output_point(p[0], p[1])).collect()
    }

    /// The feature pixel intensities of one cascade, as dlib's `extract_feature_pixel_values`.
    fn sample_features(
        &self,
        image: &GreyImage,
        to_image: &BoxTransform,
        shape: &[f32],
        cascade: &Cascade,
        values: &mut [f32],
    ) {
        let m = self.similarity_to(shape);
        for (value, pixel) in values.iter_mut().zip(&self.features[cascade.features.clone()]) {
            let [dx, dy] = pixel.delta;
            let x = m[0][0] * dx + m[0][1] * dy + shape[2 * pixel.anchor];
            let y = m[1][0] * dx + m[1][1] * dy + shape[2 * pixel.anchor + 1];
            let (px, py) = to_image.apply(f64::from(x), f64::from(y));
            *value = f32::from(intensity_at(image, px, py));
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
        // Umeyama's fit restricted to proper rotations (what dlib's SVD-based code yields) has
        // the closed form scale·R = [[a, -b], [b, a]] / spread, with a = trace(cov) and
        // b = cov(1,0) - cov(0,1); both sides of dlib's `cov /= n` cancel n except in the
        // last bits, which the cast to f32 removes.
        let a = (cov[0][0] + cov[1][1]) / count / self.reference_spread;
        let b = (cov[1][0] - cov[0][1]) / count / self.reference_spread;
        [[a as f32, -b as f32], [b as f32, a as f32]]
    }

    /// Where in `leaves` the values `tree` selects for these features start, as dlib's
    /// `regression_tree::operator()` walks it.
    fn leaf_start(&self, tree: &Tree, features: &[f32]) -> usize {
        let splits = &self.splits[tree.first_split..tree.first_split + tree.splits];
        let mut node = 0;
        while let Some(split) = splits.get(node) {
            let difference = features[split.first as usize] - features[split.second as usize];
            node = if difference > split.threshold { 2 * node + 1 } else { 2 * node + 2 };
        }
        tree.first_leaf_value + (node - splits.len()) * self.initial_shape.len()
    }
}

/// Adds the leaves starting at `starts` to `shape`, in their order, as dlib's
/// `current_shape += tree(...)` does tree by tree. Each value sees the same additions in the
/// same order; going through the trees once per group of values instead keeps many leaves'
/// memory loads in flight at once, which is what bounds the speed (the leaves do not fit in
/// cache).
fn add_leaves(shape: &mut [f32], leaves: &[f32], starts: &[usize]) {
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
fn add_to(shape: &mut [f32], leaf: &[f32]) {
    for (s, l) in shape.iter_mut().zip(leaf) {
        *s += l;
    }
}

/// The intensity of the pixel nearest `(x, y)` (dlib rounds with `floor(v + 0.5)`), or 0
/// outside the image or for a non-finite position.
fn intensity_at(image: &GreyImage, x: f64, y: f64) -> u8 {
    let (column, row) = ((x + 0.5).floor(), (y + 0.5).floor());
    // The comparisons are false for NaN, and the casts are exact once in range.
    if !(column >= 0.0 && row >= 0.0 && column < image.width as f64 && row < image.height as f64) {
        return 0;
    }
    let (column, row) = (column as usize, row as usize);
    row.checked_mul(image.width)
        .and_then(|start| start.checked_add(column))
        .and_then(|i| image.pixels.get(i))
        .copied()
        .unwrap_or(0)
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
        Self {
            scale: [corner(face.right) - left, corner(face.bottom) - top],
            offset: [left, top],
        }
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

/// Reads a model front to back, checking each part against what came before.
struct ModelParser<'r, 'b> {
    reader: &'r mut Reader<'b>,
    initial_shape: Vec<f32>,
    cascades: Vec<Cascade>,
    trees: Vec<Tree>,
    splits: Vec<Split>,
    leaves: Vec<f32>,
    /// Per cascade: one more than the largest feature index its splits use (0 if none).
    features_needed: Vec<usize>,
    /// Per cascade: the anchor landmark of each feature pixel.
    anchors: Vec<Vec<usize>>,
    /// The largest absolute value a shape coordinate can reach so far.
    shape_bound: f64,
}

impl<'r, 'b> ModelParser<'r, 'b> {
    fn new(reader: &'r mut Reader<'b>) -> Self {
        Self {
            reader,
            initial_shape: Vec::new(),
            cascades: Vec::new(),
            trees: Vec::new(),
            splits: Vec::new(),
            leaves: Vec::new(),
            features_needed: Vec::new(),
            anchors: Vec::new(),
            shape_bound: 0.0,
        }
    }

    /// The layout of dlib's `serialize(shape_predictor)`: version, initial shape, forests,
    /// anchor indices, deltas.
    fn parse(mut self) -> Result<ShapePredictor, FormatError> {
        self.version()?;
        self.initial_shape()?;
        self.forests()?;
        self.anchor_indices()?;
        let features = self.deltas()?;
        self.assemble(features)
    }

    fn version(&mut self) -> Result<(), FormatError> {
        let start = self.reader.position();
        let version = self.reader.i32()?;
        if version != MODEL_VERSION {
            return Err(self.reader.error(start, format!("shape predictor version {version}, expected 1")));
        }
        Ok(())
    }

    fn initial_shape(&mut self) -> Result<(), FormatError> {
        let start = self.reader.position();
        let dims = self.column_length("initial shape")?;
        if dims == 0 || dims % 2 != 0 {
            return Err(self.reader.error(start, format!("initial shape has {dims} values, not 2 per part")));
        }
        let mut shape = Vec::with_capacity(dims);
        for _ in 0..dims {
            shape.push(self.reader.finite_f32("initial shape value")?);
        }
        self.shape_bound = shape.iter().fold(0.0, |m, &v| m.max(f64::from(v).abs()));
        self.initial_shape = shape;
        Ok(())
    }

    fn forests(&mut self) -> Result<(), FormatError> {
        // Each float takes at least four bytes, so this bounds the leaf values from above;
        // pages never written are never touched, and the excess is returned at the end.
        self.leaves.reserve_exact(self.reader.remaining() / 4);
        let count = self.reader.len(self.reader.remaining() / 2, "cascade count")?;
        for _ in 0..count {
            self.forest()?;
        }
        self.leaves.shrink_to_fit();
        Ok(())
    }

    fn forest(&mut self) -> Result<(), FormatError> {
        let first_tree = self.trees.len();
        let count = self.reader.len(self.reader.remaining() / 4, "tree count")?;
        let mut features_needed = 0;
        let mut largest_leaf_total = 0.0;
        for _ in 0..count {
            let (needed, largest_leaf) = self.tree()?;
            features_needed = features_needed.max(needed);
            largest_leaf_total += largest_leaf;
        }
        self.check_shape_bound(largest_leaf_total)?;
        self.cascades.push(Cascade { trees: first_tree..self.trees.len(), features: 0..0 });
        self.features_needed.push(features_needed);
        Ok(())
    }

    /// Keeps every reachable shape within `SHAPE_LIMIT`.
    fn check_shape_bound(&mut self, cascade_total: f64) -> Result<(), FormatError> {
        self.shape_bound += cascade_total;
        if self.shape_bound > SHAPE_LIMIT {
            let position = self.reader.position();
            let problem = format!("leaf values can add up to {:e}", self.shape_bound);
            return Err(self.reader.error(position, problem));
        }
        Ok(())
    }

    /// One regression tree; returns the feature count its splits need and its largest
    /// absolute leaf value.
    fn tree(&mut self) -> Result<(usize, f64), FormatError> {
        let first_split = self.splits.len();
        let split_count = self.reader.len(self.reader.remaining() / 8, "split count")?;
        let mut needed = 0;
        for _ in 0..split_count {
            let split = self.split()?;
            needed = needed.max(split.first.max(split.second) as usize + 1);
            self.splits.push(split);
        }
        let start = self.reader.position();
        let leaf_count = self.reader.len(self.reader.remaining() / 4, "leaf count")?;
        // dlib walks the splits as a complete binary tree, so it needs every level full.
        if leaf_count != split_count + 1 || !leaf_count.is_power_of_two() {
            return Err(self.reader.error(
                start,
                format!("a tree with {split_count} splits has {leaf_count} leaves, not a full tree"),
            ));
        }
        let first_leaf_value = self.leaves.len();
        let mut largest = 0.0f64;
        for _ in 0..leaf_count {
            largest = largest.max(self.leaf()?);
        }
        self.trees.push(Tree { first_split, splits: split_count, first_leaf_value });
        Ok((needed, largest))
    }

    fn split(&mut self) -> Result<Split, FormatError> {
        let first = self.feature_index()?;
        let second = self.feature_index()?;
        let threshold = self.reader.finite_f32("split threshold")?;
        Ok(Split { first, second, threshold })
    }

    fn feature_index(&mut self) -> Result<u32, FormatError> {
        let start = self.reader.position();
        let index = self.reader.u64()?;
        u32::try_from(index).map_err(|_| self.reader.error(start, format!("feature index {index} too large")))
    }

    /// One leaf's shape update, appended to `leaves`; returns its largest absolute value.
    fn leaf(&mut self) -> Result<f64, FormatError> {
        let start = self.reader.position();
        let dims = self.column_length("leaf value")?;
        if dims != self.initial_shape.len() {
            let expected = self.initial_shape.len();
            return Err(self.reader.error(start, format!("leaf has {dims} values, the shape {expected}")));
        }
        let mut largest = 0.0f64;
        for _ in 0..dims {
            let value = self.reader.finite_f32("leaf value")?;
            largest = largest.max(f64::from(value).abs());
            self.leaves.push(value);
        }
        Ok(largest)
    }

    /// The row count of a `matrix<float,0,1>` header, as dlib's matrix `deserialize`: the
    /// newer format stores the dimensions negated, and the column count must be 1.
    fn column_length(&mut self, what: &str) -> Result<usize, FormatError> {
        let start = self.reader.position();
        let (mut rows, mut columns) = (self.reader.i64()?, self.reader.i64()?);
        if rows < 0 || columns < 0 {
            rows = -rows;
            columns = -columns;
        }
        let fits = usize::try_from(rows).ok().filter(|&n| n <= self.reader.remaining() / 4);
        match fits {
            Some(rows) if columns == 1 => Ok(rows),
            _ => Err(self.reader.error(start, format!("{what}: not a {rows}-row column vector"))),
        }
    }

    /// dlib's `anchor_idx`: per cascade, the landmark each feature pixel hangs from.
    fn anchor_indices(&mut self) -> Result<(), FormatError> {
        self.cascade_count_again("anchor index")?;
        let parts = self.initial_shape.len() / 2;
        for cascade in 0..self.cascades.len() {
            let start = self.reader.position();
            let count = self.reader.len(self.reader.remaining() / 2, "feature count")?;
            if count < self.features_needed[cascade] {
                let needed = self.features_needed[cascade];
                return Err(self.reader.error(
                    start,
                    format!("cascade {cascade} has {count} feature pixels, its splits use {needed}"),
                ));
            }
            let mut anchors = Vec::with_capacity(count);
            for _ in 0..count {
                let start = self.reader.position();
                let anchor = self.reader.u64()?;
                match usize::try_from(anchor).ok().filter(|&a| a < parts) {
                    Some(anchor) => anchors.push(anchor),
                    None => {
                        let problem = format!("feature anchor {anchor} is not one of the {parts} parts");
                        return Err(self.reader.error(start, problem));
                    }
                }
            }
            self.anchors.push(anchors);
        }
        Ok(())
    }

    /// dlib's `deltas`: per cascade, each feature pixel's offset from its anchor.
    fn deltas(&mut self) -> Result<Vec<FeaturePixel>, FormatError> {
        self.cascade_count_again("delta")?;
        let mut features = Vec::new();
        for cascade in 0..self.cascades.len() {
            let start = self.reader.position();
            let count = self.reader.len(self.reader.remaining() / 8, "delta count")?;
            let anchors = &self.anchors[cascade];
            if count != anchors.len() {
                let problem = format!("cascade {cascade} has {count} deltas for {} anchors", anchors.len());
                return Err(self.reader.error(start, problem));
            }
            let first = features.len();
            for &anchor in anchors {
                let x = self.reader.finite_f32("feature delta")?;
                let y = self.reader.finite_f32("feature delta")?;
                features.push(FeaturePixel { anchor, delta: [x, y] });
            }
            self.cascades[cascade].features = first..features.len();
        }
        Ok(features)
    }

    /// The outer length of `anchor_idx` and `deltas`, which must repeat the cascade count.
    fn cascade_count_again(&mut self, what: &str) -> Result<(), FormatError> {
        let start = self.reader.position();
        let count = self.reader.u64()?;
        if count != self.cascades.len() as u64 {
            let cascades = self.cascades.len();
            return Err(self.reader.error(start, format!("{count} {what} lists for {cascades} cascades")));
        }
        Ok(())
    }

    fn assemble(self, features: Vec<FeaturePixel>) -> Result<ShapePredictor, FormatError> {
        let (reference_centred, reference_spread) = centred_points(&self.initial_shape);
        let max_features = self.cascades.iter().map(|c| c.features.len()).max().unwrap_or(0);
        Ok(ShapePredictor {
            initial_shape: self.initial_shape,
            reference_centred,
            reference_spread,
            cascades: self.cascades,
            trees: self.trees,
            splits: self.splits,
            leaves: self.leaves,
            features,
            max_features,
        })
    }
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
