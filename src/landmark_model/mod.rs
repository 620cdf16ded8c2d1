//! The landmark model both sides of the round trip share: an avatar's 68 anchors as a linear
//! blendshape basis, its head pivot, the identity warp with its prior, and the default camera.
//!
//! The generator ([`crate::face`]) projects this model to make landmarks; the solver
//! ([`crate::mapper::solve`]) fits it to landmarks. Neither depends on the other: both depend on
//! this module. The basis is exact, not an approximation: the glTF morph formula is linear in the
//! weights and the node transforms are affine, so `anchors(w) = anchors(0) + Σ w_b (anchors(e_b) −
//! anchors(0))` reproduces `Avatar::morph_anchors` to rounding.

pub mod default_camera;
mod fingerprint;
mod frame;
pub mod identity;

pub use default_camera::default_camera;
pub(crate) use fingerprint::fnv1a64;
pub use frame::FaceFrame;
pub use identity::{Identity, IdentityWarp, SIGMA};

use glam::{Affine3A, Vec3};

use crate::avatar::{Avatar, MorphWeights};
use crate::blendshape::{Blendshape, Weights};
use crate::camera::Camera;
use crate::pose::HeadPose;

/// Why an avatar cannot give a landmark model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The avatar has no 68 landmark anchors.
    #[error("{0}: the avatar has no landmark anchors (face mesh extras.landmarks)")]
    NoAnchors(String),
    /// Mesh data of the wrong shape.
    #[error("face model: {0}")]
    Shape(String),
}

/// An avatar's landmarks as a linear model of the expression, plus where the head turns and where
/// identity warps act.
#[derive(Clone, Debug)]
pub struct LandmarkModel {
    pub(crate) neutral_anchors: [Vec3; 68],
    pub(crate) anchor_deltas: Box<[[Vec3; 68]; Blendshape::COUNT]>,
    pub(crate) head_pivot: Vec3,
    pub(crate) frame: FaceFrame,
}

impl LandmarkModel {
    /// Reads an avatar's anchors: morphs them once per blendshape (the mesh itself is not morphed).
    ///
    /// # Errors
    /// [`ModelError::NoAnchors`] when the avatar has no landmark anchors.
    ///
    /// # Example
    /// ```
    /// let avatar = yanimoji::avatar::load(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
    /// let model = yanimoji::LandmarkModel::from_avatar(&avatar)?;
    /// assert!(model.neutral_anchors()[36].x < model.neutral_anchors()[45].x);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn from_avatar(avatar: &Avatar) -> Result<Self, ModelError> {
        let name = avatar.source().display().to_string();
        let anchors_for = |w: Weights| avatar.morph_anchors(&MorphWeights::from(w));
        let neutral_anchors = anchors_for(Weights::NEUTRAL).ok_or(ModelError::NoAnchors(name))?;
        let mut anchor_deltas = Box::new([[Vec3::ZERO; 68]; Blendshape::COUNT]);
        for shape in Blendshape::ALL {
            let moved = anchors_for(Weights::NEUTRAL.with(shape, 1.0)).unwrap_or(neutral_anchors);
            for (d, (m, n)) in anchor_deltas[shape.index()].iter_mut().zip(moved.iter().zip(&neutral_anchors))
            {
                *d = *m - *n;
            }
        }
        Ok(Self::from_parts(neutral_anchors, anchor_deltas, avatar.head_pivot()))
    }

    /// A model from its parts; without a pivot, the head turns about a point behind the anchors'
    /// centroid by twice the nose's depth in front of the jaw ends.
    #[must_use]
    pub fn from_parts(
        neutral_anchors: [Vec3; 68],
        anchor_deltas: Box<[[Vec3; 68]; Blendshape::COUNT]>,
        head_pivot: Option<Vec3>,
    ) -> Self {
        let centroid = neutral_anchors.iter().copied().sum::<Vec3>() / 68.0;
        let depth = neutral_anchors[30].z - 0.5 * (neutral_anchors[0].z + neutral_anchors[16].z);
        let head_pivot = head_pivot.unwrap_or(centroid - Vec3::new(0.0, 0.0, 2.0 * depth.abs()));
        let frame = FaceFrame::measure(&neutral_anchors);
        Self { neutral_anchors, anchor_deltas, head_pivot, frame }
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

    /// How each anchor moves at `shape`'s weight 1.
    #[must_use]
    pub fn anchor_deltas(&self, shape: Blendshape) -> &[Vec3; 68] {
        &self.anchor_deltas[shape.index()]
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

    /// The warp of `identity` on this avatar, for [`IdentityWarp::warp_mesh`].
    #[must_use]
    pub fn identity_warp(&self, identity: &Identity) -> IdentityWarp {
        identity.warp(&self.frame)
    }

    /// The rigid transform of `pose` about this avatar's head pivot.
    #[must_use]
    pub fn pose_transform(&self, pose: &HeadPose) -> Affine3A {
        pose.transform_about(self.head_pivot)
    }

    /// The camera both sides assume when none is given ([`default_camera()`]).
    #[must_use]
    pub fn default_camera(&self) -> Camera {
        default_camera(&self.neutral_anchors)
    }

    /// Which anchors a blendshape moves by more than `min_m` metres.
    #[must_use]
    pub fn moved_by(&self, shape: Blendshape, min_m: f32) -> Vec<usize> {
        let delta = &self.anchor_deltas[shape.index()];
        (0..68).filter(|&i| delta[i].length() > min_m).collect()
    }
}
