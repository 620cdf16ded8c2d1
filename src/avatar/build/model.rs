//! The avatar's parts in memory: the model under construction (skin, brows, eyes, mouth) and the
//! finished parts with their sparse targets (assembled by `assemble`, displaced by `targets`).

use glam::{DVec3, Vec3};

use super::brows::Brows;
use super::eyes::{self, Eyes};
use super::mesh::Part;
use super::mouth;
use super::skin::{self, Skin};

/// The parts under construction, before the targets.
#[derive(Clone, Debug)]
pub struct Model {
    /// The skin.
    pub skin: Skin,
    /// Neutral skin normals.
    pub skin_normals: Vec<DVec3>,
    /// The brows laid on the skin.
    pub brows: Brows,
    /// Sclera, iris, pupil.
    pub eyes: Eyes,
    /// The mouth cavity.
    pub cavity: Part,
}

/// One finished primitive of the avatar's mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct BuiltPart {
    /// Name, also the material's name.
    pub name: &'static str,
    /// Neutral positions, metres.
    pub positions: Vec<Vec3>,
    /// Neutral unit normals.
    pub normals: Vec<Vec3>,
    /// Linear RGB vertex colours (multiplying the material's base colour), when the part has them.
    pub colors: Option<Vec<Vec3>>,
    /// Counter-clockwise triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Mirror partner of each vertex through x = 0.
    pub mirror: Vec<u32>,
    /// Per blendshape (seed order), the vertices that move and their deltas.
    pub targets: Vec<SparseDelta>,
}

/// A morph target's deltas on one part: only the listed vertices move.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseDelta {
    /// Strictly increasing vertex indices.
    pub indices: Vec<u32>,
    /// Position deltas, metres.
    pub positions: Vec<Vec3>,
    /// Normal deltas.
    pub normals: Vec<Vec3>,
}

impl SparseDelta {
    /// The dense position deltas for `count` vertices.
    #[must_use]
    pub fn dense_positions(&self, count: usize) -> Vec<Vec3> {
        let mut out = vec![Vec3::ZERO; count];
        for (&i, &d) in self.indices.iter().zip(&self.positions) {
            out[i as usize] = d;
        }
        out
    }
}

/// Builds the parts.
#[must_use]
pub fn model() -> Model {
    let skin = skin::build();
    let skin_normals = skin.part.symmetric_normals_of(&skin.part.positions);
    let mut brows = Brows::on(&skin);
    brows.part.positions = brows.place(&skin.part.positions, &skin_normals);
    Model { skin, skin_normals, brows, eyes: eyes::build(), cavity: mouth::cavity() }
}

/// The parts of a model in mesh order: skin, brows, sclera, iris, pupil, mouth.
#[must_use]
pub fn parts(model: &Model) -> [(&'static str, &Part); 6] {
    [
        ("skin", &model.skin.part),
        ("brows", &model.brows.part),
        ("sclera", &model.eyes.sclera),
        ("iris", &model.eyes.iris),
        ("pupil", &model.eyes.pupil),
        ("mouth", &model.cavity),
    ]
}
