//! Morphing: world-space base geometry plus sparse world-space target deltas, accumulated for a
//! weight set; and the 68 anchors' precomputed linear basis.
//!
//! The glTF formula is `p = M (p0 + Σ wᵢ Δpᵢ)` in mesh space, then the node transform `M`. `M` is
//! affine, so this equals `M p0 + Σ wᵢ (L Δpᵢ)` with `L` its linear part: the loader stores the
//! base already transformed and the deltas already multiplied by `L`, and a morph is a copy plus
//! a sparse accumulation. Normals follow `n = normalize(C (n0 + Σ wᵢ Δnᵢ))` with `C` the
//! inverse-transpose; the loader divides each vertex's `C Δnᵢ` by `|C n0|` so the stored base
//! normal is unit and untouched vertices need no renormalisation.

use glam::Vec3;

use super::{MorphWeights, PosedMesh};
use crate::blendshape::Blendshape;

/// One target slot of one mesh instance: how its weight is chosen.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Slot {
    /// Target index within its mesh (what `MorphWeights::by_index` names).
    pub index: usize,
    /// The blendshape its name maps to.
    pub blendshape: Option<Blendshape>,
    /// The node's `weights`, else the mesh's, else 0.
    pub default_weight: f32,
}

impl Slot {
    /// The weight this slot takes (see [`MorphWeights`]); the last `by_index` entry wins.
    pub fn weight(&self, weights: &MorphWeights) -> f32 {
        if let Some(&(_, w)) = weights.by_index.iter().rev().find(|(i, _)| *i == self.index) {
            return w;
        }
        match self.blendshape {
            Some(b) => weights.blendshapes[b],
            None => self.default_weight,
        }
    }
}

/// One vertex moved by one target, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Delta {
    pub vertex: u32,
    pub position: Vec3,
    /// Scaled so it adds to the unit base normal (see the module comment).
    pub normal: Vec3,
}

/// A target of one mesh instance: its slot and its nonzero deltas.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SparseTarget {
    pub slot: Slot,
    pub deltas: Vec<Delta>,
    pub moves_normals: bool,
}

/// One primitive of one mesh instance: its vertex range and targets.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Part {
    /// Which mesh instance (node) it belongs to; its primitives share weights.
    pub instance: usize,
    pub first_vertex: usize,
    pub vertex_count: usize,
    pub targets: Vec<SparseTarget>,
}

/// The 68 anchors as an affine function of the weights: `base + Σ wᵢ deltaᵢ`, flattened xyz.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct AnchorBasis {
    pub base: [f32; 204],
    /// Only slots that move at least one anchor.
    pub targets: Vec<(Slot, [f32; 204])>,
}

/// Everything morphing needs, built once by the loader.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Deformation {
    pub base_positions: Vec<Vec3>,
    pub base_normals: Vec<Vec3>,
    pub parts: Vec<Part>,
    pub anchors: Option<AnchorBasis>,
}

impl Deformation {
    /// Writes the morphed world-space mesh into `out`, reusing its buffers.
    pub fn morph_into(&self, weights: &MorphWeights, out: &mut PosedMesh) {
        out.positions.clear();
        out.positions.extend_from_slice(&self.base_positions);
        out.normals.clear();
        out.normals.extend_from_slice(&self.base_normals);
        for part in &self.parts {
            let mut normals_moved = false;
            for target in &part.targets {
                let w = target.slot.weight(weights);
                if w == 0.0 {
                    continue;
                }
                if target.moves_normals {
                    normals_moved = true;
                    for d in &target.deltas {
                        out.positions[d.vertex as usize] += w * d.position;
                        out.normals[d.vertex as usize] += w * d.normal;
                    }
                } else {
                    for d in &target.deltas {
                        out.positions[d.vertex as usize] += w * d.position;
                    }
                }
            }
            if normals_moved {
                let range = part.first_vertex..part.first_vertex + part.vertex_count;
                for (n, base) in out.normals[range.clone()].iter_mut().zip(&self.base_normals[range]) {
                    *n = n.try_normalize().unwrap_or(*base);
                }
            }
        }
    }

    /// The 68 anchors for these weights.
    pub fn anchors(&self, weights: &MorphWeights) -> Option<[Vec3; 68]> {
        let basis = self.anchors.as_ref()?;
        let mut sum = basis.base;
        for (slot, delta) in &basis.targets {
            let w = slot.weight(weights);
            if w != 0.0 {
                for (s, d) in sum.iter_mut().zip(delta) {
                    *s += w * d;
                }
            }
        }
        Some(std::array::from_fn(|j| Vec3::new(sum[3 * j], sum[3 * j + 1], sum[3 * j + 2])))
    }
}

/// Builds the anchor basis from each anchor's triangle vertices and barycentric weights.
///
/// Anchors may lie on several primitives; contributions of the same target of the same mesh
/// instance (one weight) are summed into one entry.
pub(crate) fn anchor_basis(
    base_positions: &[Vec3],
    parts: &[Part],
    anchors: &[([u32; 3], Vec3); 68],
) -> AnchorBasis {
    let blend = |values: &[Vec3], (tri, bary): &([u32; 3], Vec3)| {
        bary.x * values[tri[0] as usize] + bary.y * values[tri[1] as usize] + bary.z * values[tri[2] as usize]
    };
    let mut base = [0.0; 204];
    for (j, anchor) in anchors.iter().enumerate() {
        base[3 * j..3 * j + 3].copy_from_slice(&blend(base_positions, anchor).to_array());
    }
    // A dense scratch of one target's position deltas, filled and cleared per target.
    let mut scratch = vec![Vec3::ZERO; base_positions.len()];
    let mut targets: Vec<((usize, usize), Slot, [f32; 204])> = Vec::new();
    for part in parts {
        for target in &part.targets {
            for d in &target.deltas {
                scratch[d.vertex as usize] = d.position;
            }
            let mut delta = [0.0; 204];
            for (j, anchor) in anchors.iter().enumerate() {
                delta[3 * j..3 * j + 3].copy_from_slice(&blend(&scratch, anchor).to_array());
            }
            for d in &target.deltas {
                scratch[d.vertex as usize] = Vec3::ZERO;
            }
            if delta.iter().all(|&v| v == 0.0) {
                continue;
            }
            let key = (part.instance, target.slot.index);
            match targets.iter_mut().find(|(k, _, _)| *k == key) {
                Some((_, _, sum)) => sum.iter_mut().zip(delta).for_each(|(s, d)| *s += d),
                None => targets.push((key, target.slot.clone(), delta)),
            }
        }
    }
    AnchorBasis { base, targets: targets.into_iter().map(|(_, slot, delta)| (slot, delta)).collect() }
}
