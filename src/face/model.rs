//! The generator's view of an avatar: its 68 anchors as a linear blendshape basis, the head pivot,
//! the identity frame, and the face patch the silhouette jaw points search — all computed once,
//! so a sample costs a few hundred multiply-adds and no allocation.
//!
//! The basis is exact, not an approximation: the glTF morph formula is linear in the weights and
//! the node transforms are affine, so `anchors(w) = anchors(0) + Σ w_b (anchors(e_b) − anchors(0))`
//! reproduces `Avatar::morph_anchors` to rounding.

use glam::Vec3;

use crate::avatar::{Avatar, MorphWeights, PosedMesh};
use crate::blendshape::{Blendshape, Weights};

use super::identity::FaceFrame;
use super::patch::FacePatch;

/// Why an avatar cannot drive the generator.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The avatar has no 68 landmark anchors.
    #[error("{0}: the avatar has no landmark anchors (face mesh extras.landmarks)")]
    NoAnchors(String),
    /// Mesh data of the wrong shape.
    #[error("face model: {0}")]
    Shape(String),
}

/// The avatar, reduced to what the generator needs.
#[derive(Clone, Debug)]
pub struct FaceModel {
    pub(crate) neutral_anchors: [Vec3; 68],
    pub(crate) anchor_deltas: Box<[[Vec3; 68]; Blendshape::COUNT]>,
    pub(crate) head_pivot: Vec3,
    pub(crate) frame: FaceFrame,
    pub(crate) patch: FacePatch,
}

/// A mesh, its triangles and its 51 blendshape displacements (positions and normals), the raw
/// input of [`FaceModel::from_parts`].
#[derive(Clone, Debug, Default)]
pub struct MeshBasis {
    /// The neutral mesh.
    pub neutral: PosedMesh,
    /// Triangles (vertex indices, counter-clockwise seen from outside); without them the
    /// silhouette contour keeps the anchors.
    pub triangles: Vec<[u32; 3]>,
    /// `(shape, position deltas, normal deltas)`; shapes that move no vertex may be left out.
    pub deltas: Vec<(Blendshape, Vec<Vec3>, Vec<Vec3>)>,
}

impl FaceModel {
    /// Reads an avatar: morphs it once per blendshape to extract the anchor and mesh bases.
    ///
    /// # Errors
    /// [`ModelError::NoAnchors`] when the avatar has no landmark anchors.
    pub fn from_avatar(avatar: &Avatar) -> Result<Self, ModelError> {
        let name = avatar.source().display().to_string();
        let anchors_for = |w: Weights| avatar.morph_anchors(&MorphWeights::from(w));
        let neutral_anchors = anchors_for(Weights::NEUTRAL).ok_or(ModelError::NoAnchors(name))?;
        let neutral = avatar.morph(&MorphWeights::from(Weights::NEUTRAL));
        let mut anchor_deltas = Box::new([[Vec3::ZERO; 68]; Blendshape::COUNT]);
        let mut deltas = Vec::new();
        for shape in Blendshape::ALL {
            let unit = Weights::NEUTRAL.with(shape, 1.0);
            let moved = anchors_for(unit).unwrap_or(neutral_anchors);
            for (d, (m, n)) in anchor_deltas[shape.index()].iter_mut().zip(moved.iter().zip(&neutral_anchors))
            {
                *d = *m - *n;
            }
            let mesh = avatar.morph(&MorphWeights::from(unit));
            let dp: Vec<Vec3> = mesh.positions.iter().zip(&neutral.positions).map(|(a, b)| *a - *b).collect();
            if dp.iter().any(|d| *d != Vec3::ZERO) {
                let dn = mesh.normals.iter().zip(&neutral.normals).map(|(a, b)| *a - *b).collect();
                deltas.push((shape, dp, dn));
            }
        }
        let pivot = avatar.head_pivot();
        let triangles = avatar.topology().triangles.clone();
        Self::from_parts(neutral_anchors, anchor_deltas, pivot, &MeshBasis { neutral, triangles, deltas })
    }

    /// Builds the model from its parts (what [`FaceModel::from_avatar`] extracts). `head_pivot`
    /// defaults to the anchors' centroid moved back by the nose-to-jaw depth, roughly the neck.
    ///
    /// # Errors
    /// [`ModelError::Shape`] when the mesh's arrays disagree in length.
    pub fn from_parts(
        neutral_anchors: [Vec3; 68],
        anchor_deltas: Box<[[Vec3; 68]; Blendshape::COUNT]>,
        head_pivot: Option<Vec3>,
        mesh: &MeshBasis,
    ) -> Result<Self, ModelError> {
        let n = mesh.neutral.positions.len();
        if mesh.neutral.normals.len() != n || mesh.deltas.iter().any(|(_, p, q)| p.len() != n || q.len() != n)
        {
            return Err(ModelError::Shape(format!("{n} positions but normals or deltas of another length")));
        }
        if let Some(t) = mesh.triangles.iter().find(|t| t.iter().any(|&v| v as usize >= n)) {
            return Err(ModelError::Shape(format!("triangle {t:?} indexes past the {n} vertices")));
        }
        let centroid = neutral_anchors.iter().copied().sum::<Vec3>() / 68.0;
        let depth = neutral_anchors[30].z - 0.5 * (neutral_anchors[0].z + neutral_anchors[16].z);
        let head_pivot = head_pivot.unwrap_or(centroid - Vec3::new(0.0, 0.0, 2.0 * depth.abs()));
        let frame = FaceFrame::measure(&neutral_anchors);
        let patch = FacePatch::select(&neutral_anchors, mesh);
        Ok(Self { neutral_anchors, anchor_deltas, head_pivot, frame, patch })
    }

    /// The morphed, unposed anchors for `weights` (model/world space of the avatar).
    #[must_use]
    pub fn anchors(&self, weights: &Weights) -> [Vec3; 68] {
        let mut out = self.neutral_anchors;
        for (shape, w) in weights.nonzero() {
            let delta = &self.anchor_deltas[shape.index()];
            for (p, d) in out.iter_mut().zip(delta) {
                *p += *d * w;
            }
        }
        out
    }

    /// The neutral anchors.
    #[must_use]
    pub fn neutral_anchors(&self) -> &[Vec3; 68] {
        &self.neutral_anchors
    }

    /// The head's centre of rotation.
    #[must_use]
    pub fn head_pivot(&self) -> Vec3 {
        self.head_pivot
    }

    /// Where identity warps act on this avatar.
    #[must_use]
    pub fn frame(&self) -> &FaceFrame {
        &self.frame
    }

    /// How many face-patch triangles the silhouette contour has in jaw point `j`'s sector (0–16).
    #[must_use]
    pub fn silhouette_candidates(&self, j: usize) -> usize {
        self.patch.len_of(j)
    }

    /// Which anchors a blendshape moves by more than `min_m` metres.
    #[must_use]
    pub fn moved_by(&self, shape: Blendshape, min_m: f32) -> Vec<usize> {
        let delta = &self.anchor_deltas[shape.index()];
        (0..68).filter(|&i| delta[i].length() > min_m).collect()
    }
}
