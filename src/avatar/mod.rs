//! glTF avatars with morph targets: the loaded data (`Avatar`), and the posed result (`PosedMesh`).
//!
//! `avatar::load` validates everything; after it, morphing cannot fail. All primitives of the
//! default scene are flattened into one vertex and triangle list (`Topology`), each `Part`
//! remembering its vertex range, node transform and morph deltas.

mod material;

pub use material::{Material, Texture};

use glam::{Affine3A, Vec2, Vec3, Vec4};

use crate::blendshape::Blendshape;

/// Where one of the 68 landmarks sits on the surface: a triangle of the flattened [`Topology`]
/// and barycentric coordinates, so the landmark moves exactly with the morphed surface.
///
/// In a glTF file the anchors are stored in the face mesh's `extras` as
/// `"landmarks": [{"primitive": p, "triangle": t, "barycentric": [a, b, c]}, …68]`, `t` indexing
/// that primitive's triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandmarkAnchor {
    /// Index into `Topology::triangles`.
    pub triangle: u32,
    /// Weights of the triangle's three vertices, summing to 1.
    pub barycentric: Vec3,
}

/// One morph target slot of a mesh: its name (from `mesh.extras.targetNames`) and the blendshape
/// the name maps to, if any.
#[derive(Clone, Debug, PartialEq)]
pub struct MorphTarget {
    /// Target index within the mesh.
    pub index: usize,
    /// The name, or `target_<index>` when the file gives none.
    pub name: String,
    /// The seed blendshape the name maps to (by seed or ARKit name).
    pub blendshape: Option<Blendshape>,
}

/// Everything that does not change when the avatar is morphed or posed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Topology {
    /// Triangles as indices into the flattened vertex list, counter-clockwise front faces.
    pub triangles: Vec<[u32; 3]>,
    /// Material index of each triangle (into `Avatar::materials`).
    pub triangle_materials: Vec<u32>,
    /// TEXCOORD_0 per vertex (zero when absent).
    pub uvs: Vec<Vec2>,
    /// COLOR_0 per vertex, linear RGBA (white when absent).
    pub colors: Vec<Vec4>,
}

/// A morphed avatar in world space: one position and one unit normal per vertex of the
/// [`Topology`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PosedMesh {
    /// World-space positions.
    pub positions: Vec<Vec3>,
    /// World-space unit normals.
    pub normals: Vec<Vec3>,
}

impl PosedMesh {
    /// The same mesh moved by a rigid transform (a head pose, for instance).
    #[must_use]
    pub fn transformed(&self, transform: &Affine3A) -> Self {
        Self {
            positions: self.positions.iter().map(|&p| transform.transform_point3(p)).collect(),
            normals: self
                .normals
                .iter()
                .map(|&n| transform.transform_vector3(n).normalize_or_zero())
                .collect(),
        }
    }

    /// Axis-aligned bounds `(min, max)`; `None` for an empty mesh.
    #[must_use]
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.positions.first()?;
        Some(self.positions.iter().fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))))
    }
}
