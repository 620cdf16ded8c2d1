//! dlib's serialised shape-predictor model (`serialize(shape_predictor)`), read front to back
//! and checked part by part, into the compact form the predictor walks.

use super::leaves::LeafTable;
use super::serialize::{FormatError, Reader};

/// The only model version dlib writes (dlib/image_processing/shape_predictor.h, `deserialize`).
const MODEL_VERSION: i32 = 1;

/// Largest total a shape coordinate may reach (initial value plus the largest leaf of every
/// tree), in box units. Real models stay near 0–1; the bound keeps every sum, and the mapping
/// into pixels of any `i64` box, finite in `f32`.
const SHAPE_LIMIT: f64 = 1e15;

/// One split node: go left when `feature[first] - feature[second] > threshold`.
///
/// Features are pixel intensities, so the difference is an integer in −255..=255 and the
/// test `difference > t` of dlib's `float` threshold `t` is exactly `difference > ⌊t⌋`, with
/// `⌊t⌋` clamped to −256..=255. Six bytes a split instead of twelve: a prediction walks 7,500
/// trees spread over 1.3 MB of splits that are rarely all in cache.
#[derive(Clone, Copy, Debug)]
pub(super) struct Split {
    pub(super) first: u16,
    pub(super) second: u16,
    pub(super) threshold: i16,
}

impl Split {
    /// The split with dlib's `float` threshold `threshold` (finite).
    pub(super) fn new(first: u16, second: u16, threshold: f32) -> Self {
        Self { first, second, threshold: threshold.floor().clamp(-256.0, 255.0) as i16 }
    }
}

/// A complete binary tree: its splits in breadth-first order in `Model::splits`, its
/// `splits + 1` leaves (each a whole shape update) in `Model::leaves`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tree {
    pub(super) first_split: usize,
    pub(super) splits: usize,
    pub(super) first_leaf_value: usize,
}

/// One level of the cascade: its trees and the feature pixels they compare.
#[derive(Clone, Debug)]
pub(super) struct Cascade {
    pub(super) trees: std::ops::Range<usize>,
    pub(super) features: std::ops::Range<usize>,
}

/// A feature pixel, placed relative to one landmark of the current shape.
#[derive(Clone, Copy, Debug)]
pub(super) struct FeaturePixel {
    pub(super) anchor: u32,
    pub(super) delta: [f32; 2],
}

/// A parsed model: the initial shape and the cascades' trees, splits, leaves and feature pixels.
#[derive(Clone, Debug)]
pub(super) struct Model {
    pub(super) initial_shape: Vec<f32>,
    pub(super) cascades: Vec<Cascade>,
    pub(super) trees: Vec<Tree>,
    pub(super) splits: Vec<Split>,
    /// Every leaf of every tree, each `initial_shape.len()` values, one after another.
    pub(super) leaves: LeafTable,
    pub(super) features: Vec<FeaturePixel>,
    /// The most features any cascade uses (the size of the per-call feature buffer).
    pub(super) max_features: usize,
}

/// Reads one model from `reader` (see `ShapePredictor::from_bytes` for what is checked);
/// the caller checks that nothing follows.
pub(super) fn parse(reader: &mut Reader<'_>) -> Result<Model, FormatError> {
    ModelParser::new(reader).parse()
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
    anchors: Vec<Vec<u32>>,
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
    fn parse(mut self) -> Result<Model, FormatError> {
        self.version()?;
        self.initial_shape()?;
        self.forests()?;
        self.anchor_indices()?;
        let features = self.deltas()?;
        Ok(self.assemble(features))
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
            needed = needed.max((split.first.max(split.second) as usize).saturating_add(1));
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
        Ok(Split::new(first, second, threshold))
    }

    /// A split's feature index; dlib's models use a few hundred feature pixels per cascade,
    /// and more than 65,536 are not supported.
    fn feature_index(&mut self) -> Result<u16, FormatError> {
        let start = self.reader.position();
        let index = self.reader.u64()?;
        u16::try_from(index).map_err(|_| self.reader.error(start, format!("feature index {index} too large")))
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
            // Each feature pixel takes at least 2 bytes here and 8 in the deltas.
            let count = self.reader.len(self.reader.remaining() / 10, "feature count")?;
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
                match u32::try_from(anchor).ok().filter(|&a| (a as usize) < parts) {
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

    fn assemble(self, features: Vec<FeaturePixel>) -> Model {
        let max_features = self.cascades.iter().map(|c| c.features.len()).max().unwrap_or(0);
        Model {
            initial_shape: self.initial_shape,
            cascades: self.cascades,
            trees: self.trees,
            splits: self.splits,
            leaves: LeafTable::new(self.leaves),
            features,
            max_features,
        }
    }
}
