//! The solver's model of the 68 landmarks: neutral 3D anchors plus linear columns (blendshape or
//! identity displacements), stored sparsely per landmark for the normal equations, and the drift a
//! detector's points make as the head turns.

use glam::{DMat3, DQuat, DVec3, EulerRot};

use super::detector::{pose_features, POSE_FEATURES};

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
    /// Per pose feature ([`pose_features`]), a displacement of every anchor per unit of it
    /// (a detector profile's pose terms); empty without one.
    pub pose_terms: Vec<[DVec3; 68]>,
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
        Self { neutral, columns, pivot, pose_terms: Vec::new(), support, by_column }
    }

    /// The same basis with `pose_terms`.
    #[must_use]
    pub fn with_pose_terms(mut self, pose_terms: Vec<[DVec3; 68]>) -> Self {
        self.pose_terms = pose_terms;
        self
    }

    /// The anchors for the variable values `x` with the head turned by `rotation`: [`Self::anchors`]
    /// plus the pose terms at that rotation's yaw and pitch.
    #[must_use]
    pub fn anchors_at(&self, x: &[f64], rotation: DQuat) -> [DVec3; 68] {
        let mut out = self.anchors(x);
        if !self.pose_terms.is_empty() {
            for (a, d) in out.iter_mut().zip(self.drift(rotation)) {
                *a += d;
            }
        }
        out
    }

    /// The pose terms at `rotation`'s yaw and pitch, per anchor (zero without pose terms).
    #[must_use]
    pub fn drift(&self, rotation: DQuat) -> [DVec3; 68] {
        let mut drift = [DVec3::ZERO; 68];
        for (f, term) in rotation_features(rotation).iter().zip(&self.pose_terms) {
            for (a, d) in drift.iter_mut().zip(term) {
                *a += *d * *f;
            }
        }
        drift
    }

    /// Per anchor, the derivative of [`Self::drift`] with respect to a rotation `exp([δ]×)·R`
    /// about world axes (column `k` for `δ_k`), by central differences of the pose features.
    #[must_use]
    pub fn drift_jacobian(&self, rotation: DQuat) -> [DMat3; 68] {
        const H: f64 = 1e-6;
        let slopes: [[f64; POSE_FEATURES]; 3] = std::array::from_fn(|k| {
            let axis = DVec3::AXES[k] * H;
            let (up, down) = (
                rotation_features(DQuat::from_scaled_axis(axis) * rotation),
                rotation_features(DQuat::from_scaled_axis(-axis) * rotation),
            );
            std::array::from_fn(|j| (up[j] - down[j]) / (2.0 * H))
        });
        std::array::from_fn(|i| {
            let column = |k: usize| {
                self.pose_terms.iter().zip(&slopes[k]).map(|(term, &s)| term[i] * s).sum::<DVec3>()
            };
            DMat3::from_cols(column(0), column(1), column(2))
        })
    }

    /// The anchors for the variable values `x`, before the pose terms (see [`Self::anchors_at`]).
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

/// The pose features of a head rotation (its yaw and pitch, as [`HeadPose`](crate::pose::HeadPose)
/// reads them).
fn rotation_features(rotation: DQuat) -> [f64; POSE_FEATURES] {
    let (yaw, pitch, _) = rotation.to_euler(EulerRot::YXZ);
    pose_features(yaw.to_degrees(), pitch.to_degrees())
}
