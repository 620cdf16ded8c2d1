//! The generator's view of an avatar: the shared [`LandmarkModel`] (anchors as a linear blendshape
//! basis, head pivot, identity frame) plus the face patch the silhouette jaw points search, all
//! computed once, so a sample costs a few hundred multiply-adds and no allocation.

use glam::Vec3;

use crate::avatar::{Avatar, MorphWeights};
use crate::blendshape::{Blendshape, Weights};
use crate::landmark_model::{FaceFrame, LandmarkModel, ModelError};

use super::patch::{FacePatch, MeshBasis};

/// The avatar, reduced to what the generator needs.
#[derive(Clone, Debug)]
pub struct FaceModel {
    landmarks: LandmarkModel,
    pub(crate) patch: FacePatch,
}

impl FaceModel {
    /// Reads an avatar: morphs it once per blendshape to extract the anchor and mesh bases.
    ///
    /// # Errors
    /// [`ModelError::NoAnchors`] when the avatar has no landmark anchors.
    pub fn from_avatar(avatar: &Avatar) -> Result<Self, ModelError> {
        let landmarks = LandmarkModel::from_avatar(avatar)?;
        let neutral = avatar.morph(&MorphWeights::from(Weights::NEUTRAL));
        let mut deltas = Vec::new();
        for shape in Blendshape::ALL {
            let mesh = avatar.morph(&MorphWeights::from(Weights::NEUTRAL.with(shape, 1.0)));
            let dp: Vec<Vec3> = mesh.positions.iter().zip(&neutral.positions).map(|(a, b)| *a - *b).collect();
            if dp.iter().any(|d| *d != Vec3::ZERO) {
                let dn = mesh.normals.iter().zip(&neutral.normals).map(|(a, b)| *a - *b).collect();
                deltas.push((shape, dp, dn));
            }
        }
        let triangles = avatar.topology().triangles.clone();
        Self::with_mesh(landmarks, &MeshBasis { neutral, triangles, deltas })
    }

    /// A model from its parts (see [`LandmarkModel::from_parts`] for a missing pivot).
    ///
    /// # Errors
    /// [`ModelError::Shape`] when the mesh's arrays disagree in length.
    pub fn from_parts(
        neutral_anchors: [Vec3; 68],
        anchor_deltas: Box<[[Vec3; 68]; Blendshape::COUNT]>,
        head_pivot: Option<Vec3>,
        mesh: &MeshBasis,
    ) -> Result<Self, ModelError> {
        Self::with_mesh(LandmarkModel::from_parts(neutral_anchors, anchor_deltas, head_pivot), mesh)
    }

    fn with_mesh(landmarks: LandmarkModel, mesh: &MeshBasis) -> Result<Self, ModelError> {
        let n = mesh.neutral.positions.len();
        if mesh.neutral.normals.len() != n || mesh.deltas.iter().any(|(_, p, q)| p.len() != n || q.len() != n)
        {
            return Err(ModelError::Shape(format!("{n} positions but normals or deltas of another length")));
        }
        if let Some(t) = mesh.triangles.iter().find(|t| t.iter().any(|&v| v as usize >= n)) {
            return Err(ModelError::Shape(format!("triangle {t:?} indexes past the {n} vertices")));
        }
        let patch = FacePatch::select(landmarks.neutral_anchors(), mesh);
        Ok(Self { landmarks, patch })
    }

    /// The landmark model the generator projects (the one the mapper fits may be built apart).
    #[must_use]
    pub fn landmarks(&self) -> &LandmarkModel {
        &self.landmarks
    }

    /// The morphed, unposed anchors for `weights` (model/world space of the avatar).
    #[must_use]
    pub fn anchors(&self, weights: &Weights) -> [Vec3; 68] {
        self.landmarks.anchors(weights)
    }

    /// The neutral anchors.
    #[must_use]
    pub fn neutral_anchors(&self) -> &[Vec3; 68] {
        self.landmarks.neutral_anchors()
    }

    /// The head's centre of rotation.
    #[must_use]
    pub fn head_pivot(&self) -> Vec3 {
        self.landmarks.head_pivot()
    }

    /// Where identity warps act on this avatar.
    #[must_use]
    pub fn frame(&self) -> &FaceFrame {
        self.landmarks.frame()
    }

    /// How many face-patch triangles the silhouette contour has in jaw point `j`'s sector (0–16).
    #[must_use]
    pub fn silhouette_candidates(&self, j: usize) -> usize {
        self.patch.len_of(j)
    }

    /// Which anchors a blendshape moves by more than `min_m` metres.
    #[must_use]
    pub fn moved_by(&self, shape: Blendshape, min_m: f32) -> Vec<usize> {
        self.landmarks.moved_by(shape, min_m)
    }
}
