//! glTF avatars with morph targets: the loaded data (`Avatar`), and the posed result (`PosedMesh`).
//!
//! `avatar::load` validates everything; after it, morphing cannot fail. All primitives of the
//! default scene are flattened into one vertex and triangle list (`Topology`), each `Part`
//! remembering its vertex range, node transform and morph deltas.

pub mod animate;
pub mod build;
mod load;

pub(crate) use load::load_bytes;

/// Whether glTF URIs may leave the avatar's folder; see [`allow_outside_uris`].
static OUTSIDE_URIS: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Lets (or stops) every later [`load`] read buffer and image URIs outside the glTF's folder:
/// `..` components and absolute paths (`--allow-outside-uris`). Off by default: a downloaded
/// avatar then cannot make the program read files beside or above it.
pub fn allow_outside_uris(allow: bool) {
    OUTSIDE_URIS.store(allow, std::sync::atomic::Ordering::Relaxed);
}

pub(crate) fn outside_uris_allowed() -> bool {
    OUTSIDE_URIS.load(std::sync::atomic::Ordering::Relaxed)
}
mod material;
mod morph;
pub mod observability;
mod pack_glb;

/// The weights [`Avatar::morph`] takes (parsed and checked in `blendshape`).
pub use crate::blendshape::MorphWeights;
pub use material::{Material, Texture};
pub use pack_glb::glb_bytes;

use std::path::{Path, PathBuf};

use glam::{Affine3A, Vec2, Vec3, Vec4};

use crate::blendshape::Blendshape;

/// Where the bundled avatar lives, relative to the repository root: every command's default
/// `--avatar`. The program carries a copy of it, which [`load`] reads when this path is asked for
/// and no such file exists (a run from another directory, an installed binary).
pub const BUNDLED_PATH: &str = "avatars/yanimoji-head.glb";

/// The bundled avatar's bytes as committed when the program was built.
pub(crate) const BUNDLED_GLB: &[u8] = include_bytes!("../../avatars/yanimoji-head.glb");

/// Why a glTF file could not be loaded as an avatar. Every message names the file.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {problem}")]
pub struct LoadError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong with it.
    pub problem: String,
}

/// A loaded, validated glTF avatar. Morphing and posing it cannot fail.
/// # Example
/// ```
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// assert!(avatar.landmark_anchors().is_some() && !avatar.topology().triangles.is_empty());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Avatar {
    source: PathBuf,
    topology: Topology,
    materials: Vec<Material>,
    textures: Vec<Texture>,
    morph_targets: Vec<MorphTarget>,
    landmark_anchors: Option<[LandmarkAnchor; 68]>,
    head_pivot: Option<Vec3>,
    cameras: Vec<SceneCamera>,
    deformation: morph::Deformation,
    instances: Vec<MeshInstance>,
}

/// One node of the scene that places a mesh: what `avatar info` lists.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshInstance {
    /// The glTF mesh index.
    pub mesh: usize,
    /// The glTF node index.
    pub node: usize,
    /// The mesh's name, or empty.
    pub name: String,
    /// Number of primitives.
    pub primitives: usize,
    /// Triangles of this instance in [`Topology::triangles`].
    pub triangles: usize,
    /// Vertices of this instance.
    pub vertices: usize,
}

/// Loads a `.gltf` (external or data-URI buffers) or `.glb` file; [`BUNDLED_PATH`] falls back to
/// the program's own copy when no such file exists.
///
/// # Errors
/// A file that cannot be read, is not valid glTF 2.0, or that yanimoji cannot morph (see
/// [`LoadError`]'s message).
/// # Example
/// ```
/// let err = yanimoji::load_avatar(std::path::Path::new("no/such/avatar.glb")).unwrap_err();
/// assert!(err.to_string().contains("no/such/avatar.glb"));
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// # let _ = avatar;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn load(path: &Path) -> Result<Avatar, LoadError> {
    load::load(path)
}

impl Avatar {
    /// The file it was loaded from.
    #[must_use]
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// Triangles, materials per triangle, UVs and colours (unchanged by morphing).
    #[must_use]
    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    /// The materials (the glTF default material is appended when a primitive has none).
    #[must_use]
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// Decoded textures.
    #[must_use]
    pub fn textures(&self) -> &[Texture] {
        &self.textures
    }

    /// Every morph target slot of every mesh.
    #[must_use]
    pub fn morph_targets(&self) -> &[MorphTarget] {
        &self.morph_targets
    }

    /// The 68 landmark anchors, when the file has them.
    #[must_use]
    pub fn landmark_anchors(&self) -> Option<&[LandmarkAnchor; 68]> {
        self.landmark_anchors.as_ref()
    }

    /// The head's centre of rotation in world space, from the face mesh's `extras.headPivot`.
    #[must_use]
    pub fn head_pivot(&self) -> Option<Vec3> {
        self.head_pivot
    }

    /// The cameras of the default scene.
    #[must_use]
    pub fn cameras(&self) -> &[SceneCamera] {
        &self.cameras
    }

    /// Positions and normals in world space for these weights (glTF morph formula in mesh space,
    /// then the node transforms).
    #[must_use]
    pub fn morph(&self, weights: &MorphWeights) -> PosedMesh {
        let mut posed = PosedMesh::default();
        self.morph_into(weights, &mut posed);
        posed
    }

    /// [`Avatar::morph`] into an existing mesh, reusing its buffers (no allocation once they
    /// have grown to size).
    pub fn morph_into(&self, weights: &MorphWeights, posed: &mut PosedMesh) {
        self.deformation.morph_into(weights, posed);
    }

    /// Only the 68 landmark anchors, morphed, in world space; `None` without anchors.
    ///
    /// Precomputed at load as `base + Σ wᵢ deltaᵢ` over the targets that move an anchor, so this
    /// costs 68 × (targets with a nonzero weight) multiply-adds.
    #[must_use]
    pub fn morph_anchors(&self, weights: &MorphWeights) -> Option<[Vec3; 68]> {
        self.deformation.anchors(weights)
    }

    /// The scene's mesh nodes, in scene order.
    #[must_use]
    pub fn mesh_instances(&self) -> &[MeshInstance] {
        &self.instances
    }

    /// Number of vertices in the flattened mesh.
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.deformation.base_positions.len()
    }
}

/// A camera from the glTF file, in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneCamera {
    /// The camera's (or its node's) name.
    pub name: String,
    /// Camera-to-world transform of its node (looking down local −Z), made rigid: the node's
    /// scale is dropped (it does not change what a pinhole camera sees).
    pub world_from_camera: Affine3A,
    /// Vertical field of view in degrees (perspective cameras only are kept).
    pub vertical_fov_deg: f32,
}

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
    /// The glTF mesh the target belongs to.
    pub mesh: usize,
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
/// # Example
/// ```
/// use yanimoji::{Blendshape, MorphWeights, Weights};
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// let rest = avatar.morph(&MorphWeights::default());
/// let open = avatar.morph(&MorphWeights::from(Weights::NEUTRAL.with(Blendshape::JawOpen, 1.0)));
/// assert_eq!(rest.positions.len(), open.positions.len());
/// assert_ne!(rest.positions, open.positions);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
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
