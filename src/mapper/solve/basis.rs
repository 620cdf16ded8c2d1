//! The solver's model of the 68 landmarks: neutral 3D anchors plus linear columns (blendshape or
//! identity displacements), stored sparsely per landmark for the normal equations.

use glam::DVec3;

/// One unknown of the linear model: its displacement of every anchor per unit, its bounds and
/// its ridge weight (in squared pixels per unit², added to the normal equations).
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// Displacement of each anchor per unit of this variable, model space, metres.
    pub deltas: [DVec3; 68],
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Ridge (Tikhonov) weight pulling the variable to `prior`.
    pub ridge: f64,
    /// Where the ridge pulls.
    pub prior: f64,
    /// Lasso weight (px² per unit) on `x − prior`, for variables bounded below by their prior
    /// (`lo == prior`, as weights are): a constant push towards the prior, which keeps inactive
    /// shapes at exactly zero under landmark noise. Must be 0 when `lo < prior`.
    pub l1: f64,
}

/// `anchors(x) = neutral + Σ_k x_k · columns[k].deltas`, with the per-landmark sparsity the
/// normal equations exploit.
#[derive(Clone, Debug)]
pub struct LinearBasis {
    /// Neutral anchors in model space.
    pub neutral: [DVec3; 68],
    /// The unknowns.
    pub columns: Vec<Column>,
    /// The head's centre of rotation in model space.
    pub pivot: DVec3,
    /// For each landmark, the columns that move it and by how much per unit.
    pub(super) support: Vec<Vec<(usize, DVec3)>>,
    /// For each column, the landmarks it moves and by how much per unit (the same entries).
    by_column: Vec<Vec<(usize, DVec3)>>,
}

/// Displacements below this (metres per unit) are treated as zero: 1 µm.
const NEGLIGIBLE_M: f64 = 1e-6;

impl LinearBasis {
    /// Builds the basis and its sparsity pattern.
    #[must_use]
    pub fn new(neutral: [DVec3; 68], columns: Vec<Column>, pivot: DVec3) -> Self {
        let support = (0..68)
            .map(|i| {
                columns
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.deltas[i].length() > NEGLIGIBLE_M)
                    .map(|(k, c)| (k, c.deltas[i]))
                    .collect()
            })
            .collect::<Vec<Vec<_>>>();
        let by_column = (0..columns.len())
            .map(|k| {
                (0..68).filter_map(|i| support[i].iter().find(|e| e.0 == k).map(|&(_, d)| (i, d))).collect()
            })
            .collect();
        Self { neutral, columns, pivot, support, by_column }
    }

    /// The anchors for the variable values `x`.
    #[must_use]
    pub fn anchors(&self, x: &[f64]) -> [DVec3; 68] {
        let mut out = self.neutral;
        // Column by column, skipping zeros: a frame has a handful of non-zero weights of ~50, and
        // each anchor still sums its terms in column order.
        for (column, &xk) in self.by_column.iter().zip(x) {
            if xk != 0.0 {
                for &(i, d) in column {
                    out[i] += d * xk;
                }
            }
        }
        out
    }
}
