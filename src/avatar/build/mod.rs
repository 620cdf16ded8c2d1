//! The bundled avatar, built procedurally: `build()` returns the exact bytes of
//! `avatars/yanimoji-head.glb` (the committed file is what this writes; a test compares).
//!
//! Pipeline: `sculpt` (the skin's distance field and ray family) → `skin` (the grid with eye and
//! mouth slits) → `brows`, `eyes`, `mouth` (the other parts) → `targets` (51 displacement fields)
//! → `assemble` (normals, deltas, mirroring, into `model`'s parts) → `anchors` (68 landmarks) →
//! `glb` (the bytes). Writing the file is the caller's (`yanimoji avatar build`): an early stage
//! does not depend on the output module.

mod anchors;
mod assemble;
mod brows;
mod eyes;
mod glb;
mod mesh;
mod model;
mod mouth;
mod sculpt;
mod skin;
mod targets;

use glam::Vec3;

use crate::blendshape::{Blendshape, Weights};

pub use anchors::{mirror_landmark, Anchor};
pub use model::{BuiltPart, SparseDelta};

/// The neck pivot for head rotation: between the ears and a little below them.
pub const HEAD_PIVOT: Vec3 = Vec3::new(0.0, -0.04, -0.02);

/// The avatar in memory, exactly as it is written to the file.
#[derive(Clone, Debug, PartialEq)]
pub struct BuiltAvatar {
    /// The primitives in mesh order: skin, brows, sclera, iris, pupil, mouth.
    pub parts: Vec<BuiltPart>,
    /// The 68 landmark anchors (iBUG order).
    pub anchors: Vec<Anchor>,
    /// The neck pivot, model space.
    pub head_pivot: Vec3,
}

impl BuiltAvatar {
    /// Positions of every part for blendshape weights (the glTF morph formula).
    #[must_use]
    pub fn morph(&self, weights: &Weights) -> Vec<Vec<Vec3>> {
        self.parts
            .iter()
            .map(|part| {
                let mut out = part.positions.clone();
                for (shape, w) in weights.nonzero() {
                    let t = &part.targets[shape.index()];
                    for (&i, &d) in t.indices.iter().zip(&t.positions) {
                        out[i as usize] += d * w;
                    }
                }
                out
            })
            .collect()
    }

    /// The 68 landmarks for blendshape weights.
    #[must_use]
    pub fn landmarks(&self, weights: &Weights) -> Vec<Vec3> {
        let posed = self.morph(weights);
        self.anchors
            .iter()
            .map(|a| {
                let part = &self.parts[a.primitive as usize];
                let tri = part.triangles[a.triangle as usize];
                let p = &posed[a.primitive as usize];
                (0..3).map(|k| p[tri[k] as usize] * a.barycentric[k]).sum()
            })
            .collect()
    }

    /// Number of triangles over all parts.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.parts.iter().map(|p| p.triangles.len()).sum()
    }
}

/// Builds the avatar in memory.
#[must_use]
pub fn build_avatar() -> BuiltAvatar {
    let model = model::model();
    let parts = assemble::finish(&model);
    BuiltAvatar { parts, anchors: anchors::anchors(&model), head_pivot: HEAD_PIVOT }
}

/// The `.glb` bytes of the bundled avatar.
#[must_use]
pub fn build() -> Vec<u8> {
    to_glb(&build_avatar())
}

/// The `.glb` bytes of a built avatar.
#[must_use]
pub fn to_glb(avatar: &BuiltAvatar) -> Vec<u8> {
    let extras = glb::Extras {
        target_names: Blendshape::ALL.iter().map(|b| b.seed_name()).collect(),
        landmarks: &avatar.anchors,
        head_pivot: avatar.head_pivot.to_array(),
    };
    glb::to_glb(&avatar.parts, &extras)
}
