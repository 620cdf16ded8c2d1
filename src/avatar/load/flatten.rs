//! Flattening mesh instances into one world-space vertex and triangle list, with each target's
//! deltas made sparse and moved to world space (see `avatar::morph` for why that is exact).

use glam::{Affine3A, Mat3A, Vec3};

use super::primitive::{MeshData, PrimitiveData};
use crate::avatar::morph::{Deformation, Delta, Part, Slot, SparseTarget};
use crate::avatar::Topology;
use crate::blendshape::Blendshape;

/// A node's world transform, with what transforming positions, normals and windings needs.
pub(super) struct Placement {
    pub world: Affine3A,
    /// The inverse-transpose up to a positive factor (normals are renormalised).
    normal: Mat3A,
    /// A negative determinant mirrors, so windings flip to stay counter-clockwise (glTF §3.7.4).
    pub flip: bool,
}

impl Placement {
    pub fn new(world: Affine3A) -> Self {
        let m = world.matrix3;
        // The cofactor matrix is det · M⁻ᵀ and exists even for a singular M; the sign keeps
        // mirrored normals pointing outwards.
        let cofactor =
            Mat3A::from_cols(m.y_axis.cross(m.z_axis), m.z_axis.cross(m.x_axis), m.x_axis.cross(m.y_axis));
        let flip = m.determinant() < 0.0;
        Self { world, normal: if flip { -cofactor } else { cofactor }, flip }
    }
}

/// The slots of one mesh instance: names → blendshapes, node weights over mesh weights.
pub(super) fn slots(node: &gltf::Node<'_>, data: &MeshData, label: &str) -> Result<Vec<Slot>, String> {
    let count = data.target_names.len();
    let defaults = match node.weights() {
        Some(w) if w.len() != count => {
            return Err(format!(
                "node {}: weights has {} values, {label} has {count} morph targets",
                node.index(),
                w.len()
            ))
        }
        Some(w) if w.iter().any(|v| !v.is_finite()) => {
            return Err(format!("node {}: weights are not finite", node.index()))
        }
        Some(w) => w,
        None => &data.default_weights[..],
    };
    Ok((0..count)
        .map(|index| Slot {
            index,
            blendshape: Blendshape::from_name(&data.target_names[index]),
            default_weight: defaults[index],
        })
        .collect())
}

/// The flattened scene so far.
#[derive(Default)]
pub(super) struct Flat {
    pub topology: Topology,
    pub deformation: Deformation,
    pub uses_default_material: bool,
}

impl Flat {
    /// Appends one primitive of mesh instance `instance`; `label` names it in messages.
    pub fn add_primitive(
        &mut self,
        instance: usize,
        prim: &PrimitiveData,
        slots: &[Slot],
        placement: &Placement,
        default_material: usize,
        label: &str,
    ) -> Result<(), String> {
        let first = self.deformation.base_positions.len();
        if first + prim.positions.len() > u32::MAX as usize {
            return Err("more than 2³² vertices".into());
        }
        let mut normal_scales = Vec::with_capacity(prim.normals.len());
        for (&position, &normal) in prim.positions.iter().zip(&prim.normals) {
            let world = placement.world.transform_point3(position);
            if !world.is_finite() {
                return Err(format!("{label}: a world-space position is not finite"));
            }
            self.deformation.base_positions.push(world);
            let n = placement.normal * normal;
            let scale = n.length();
            normal_scales.push(if scale > 0.0 && scale.is_finite() { scale } else { 1.0 });
            self.deformation.base_normals.push(n.normalize_or_zero());
        }
        let topology = &mut self.topology;
        topology.uvs.extend_from_slice(&prim.uvs);
        topology.colors.extend_from_slice(&prim.colors);
        let material = prim.material.unwrap_or(default_material) as u32;
        self.uses_default_material |= prim.material.is_none();
        let offset = first as u32;
        for &[a, b, c] in &prim.triangles {
            let t = if placement.flip { [a, c, b] } else { [a, b, c] };
            topology.triangles.push(t.map(|v| v + offset));
            topology.triangle_materials.push(material);
        }
        let mut targets = Vec::with_capacity(prim.targets.len());
        for (target, slot) in prim.targets.iter().zip(slots) {
            let deltas: Vec<Delta> = (0..prim.positions.len())
                .filter(|&v| target.positions[v] != Vec3::ZERO || target.normals[v] != Vec3::ZERO)
                .map(|v| Delta {
                    vertex: (first + v) as u32,
                    position: placement.world.matrix3 * target.positions[v],
                    // Scaled by the base normal's length so it adds to the unit base normal.
                    normal: placement.normal * target.normals[v] / normal_scales[v],
                })
                .collect();
            if deltas.iter().any(|d| !d.position.is_finite() || !d.normal.is_finite()) {
                return Err(format!("{label}: morph target {} is not finite in world space", slot.index));
            }
            let moves_normals = deltas.iter().any(|d| d.normal != Vec3::ZERO);
            targets.push(SparseTarget { slot: slot.clone(), deltas, moves_normals });
        }
        self.deformation.parts.push(Part {
            instance,
            first_vertex: first,
            vertex_count: prim.positions.len(),
            targets,
        });
        Ok(())
    }
}
