//! `avatar::load`: a glTF file → a validated [`Avatar`], flattening every mesh instance of the
//! default scene into world space and precomputing what fast morphing needs.

mod accessor;
mod container;
mod extras;
mod materials;
mod primitive;
mod scene;

use std::path::Path;

use glam::{Mat3A, Vec3};

use super::morph::{anchor_basis, Deformation, Delta, Part, Slot, SparseTarget};
use super::{Avatar, LandmarkAnchor, LoadError, Material, MeshInstance, MorphTarget, Topology};
use crate::blendshape::Blendshape;
use primitive::{mesh_label, MeshData};

/// Loads and validates `path` (see [`crate::avatar::load`]).
pub(crate) fn load(path: &Path) -> Result<Avatar, LoadError> {
    build(path).map_err(|problem| LoadError { path: path.to_path_buf(), problem })
}

/// The normal matrix of `m`: the inverse-transpose up to a positive factor (the cofactor matrix
/// times the determinant's sign), defined even for a singular `m`; normals are renormalised.
fn normal_matrix(m: &Mat3A) -> Mat3A {
    let c = Mat3A::from_cols(m.y_axis.cross(m.z_axis), m.z_axis.cross(m.x_axis), m.x_axis.cross(m.y_axis));
    if m.determinant() < 0.0 {
        -c
    } else {
        c
    }
}

fn build(path: &Path) -> Result<Avatar, String> {
    let source = container::open(path)?;
    let (document, buffers) = (&source.document, &source.buffers);
    let scene = scene::traverse(document)?;
    let (mut materials, textures) = materials::read(document, buffers, &source.base_dir)?;
    let default_material = materials.len();

    let mut meshes: Vec<Option<MeshData>> = (0..document.meshes().len()).map(|_| None).collect();
    let mut topology = Topology::default();
    let mut deformation = Deformation::default();
    let mut instances = Vec::new();
    let mut uses_default_material = false;
    let mut face_mesh: Option<usize> = None;
    let mut landmark_anchors: Option<[LandmarkAnchor; 68]> = None;
    let mut head_pivot = None;

    for (instance, placed) in scene.meshes.iter().enumerate() {
        let mesh = placed.node.mesh().expect("scene::traverse keeps mesh nodes only");
        let label = mesh_label(&mesh);
        if meshes[mesh.index()].is_none() {
            meshes[mesh.index()] = Some(primitive::read_mesh(&mesh, buffers)?);
        }
        let data = meshes[mesh.index()].as_ref().expect("just read");
        let target_count = data.target_names.len();
        let defaults = match placed.node.weights() {
            Some(w) if w.len() != target_count => {
                return Err(format!(
                    "node {}: weights has {} values, {label} has {target_count} morph targets",
                    placed.node.index(),
                    w.len()
                ))
            }
            Some(w) if w.iter().any(|v| !v.is_finite()) => {
                return Err(format!("node {}: weights are not finite", placed.node.index()))
            }
            Some(w) => w.to_vec(),
            None => data.default_weights.clone(),
        };
        let slots: Vec<Slot> = (0..target_count)
            .map(|index| Slot {
                index,
                blendshape: Blendshape::from_name(&data.target_names[index]),
                default_weight: defaults[index],
            })
            .collect();
        let world = placed.world;
        let linear = world.matrix3;
        let normal_m = normal_matrix(&linear);
        let flip = linear.determinant() < 0.0;
        let mut triangle_offsets = Vec::new();
        let (mut triangles, mut vertices) = (0, 0);
        for (p, prim) in data.primitives.iter().enumerate() {
            let first = deformation.base_positions.len();
            if first + prim.positions.len() > u32::MAX as usize {
                return Err("more than 2³² vertices".into());
            }
            triangle_offsets.push(topology.triangles.len());
            let mut normal_scales = Vec::with_capacity(prim.normals.len());
            for (&position, &normal) in prim.positions.iter().zip(&prim.normals) {
                let p_world = world.transform_point3(position);
                if !p_world.is_finite() {
                    return Err(format!("{label} primitive {p}: a world-space position is not finite"));
                }
                deformation.base_positions.push(p_world);
                let n = normal_m * normal;
                let scale = n.length();
                normal_scales.push(if scale > 0.0 && scale.is_finite() { scale } else { 1.0 });
                deformation.base_normals.push(n.normalize_or_zero());
            }
            topology.uvs.extend_from_slice(&prim.uvs);
            topology.colors.extend_from_slice(&prim.colors);
            let material = prim.material.unwrap_or(default_material) as u32;
            uses_default_material |= prim.material.is_none();
            let offset = first as u32;
            for &[a, b, c] in &prim.triangles {
                let t = if flip { [a, c, b] } else { [a, b, c] };
                topology.triangles.push(t.map(|v| v + offset));
                topology.triangle_materials.push(material);
            }
            let targets = prim
                .targets
                .iter()
                .zip(&slots)
                .map(|(target, slot)| {
                    let deltas: Vec<Delta> = (0..prim.positions.len())
                        .filter(|&v| target.positions[v] != Vec3::ZERO || target.normals[v] != Vec3::ZERO)
                        .map(|v| Delta {
                            vertex: (first + v) as u32,
                            position: linear * target.positions[v],
                            normal: normal_m * target.normals[v] / normal_scales[v],
                        })
                        .collect();
                    if deltas.iter().any(|d| !d.position.is_finite() || !d.normal.is_finite()) {
                        return Err(format!(
                            "{label} primitive {p}: morph target {} is not finite in world space",
                            slot.index
                        ));
                    }
                    let moves_normals = deltas.iter().any(|d| d.normal != Vec3::ZERO);
                    Ok(SparseTarget { slot: slot.clone(), deltas, moves_normals })
                })
                .collect::<Result<_, String>>()?;
            deformation.parts.push(Part {
                instance,
                first_vertex: first,
                vertex_count: prim.positions.len(),
                targets,
            });
            triangles += prim.triangles.len();
            vertices += prim.positions.len();
        }
        instances.push(MeshInstance {
            mesh: mesh.index(),
            node: placed.node.index(),
            name: data.name.clone(),
            primitives: data.primitives.len(),
            triangles,
            vertices,
        });
        if let Some(extras) = &data.face {
            match face_mesh {
                Some(other) if other != mesh.index() => {
                    return Err(format!(
                        "both mesh {other} and {label} carry face extras (landmarks/headPivot)"
                    ))
                }
                // Another instance of the face mesh: the first instance in scene order is the face.
                Some(_) => {}
                None => {
                    face_mesh = Some(mesh.index());
                    head_pivot = extras.head_pivot.map(|p| world.transform_point3(p));
                    landmark_anchors = extras.anchors.as_ref().map(|stored| {
                        std::array::from_fn(|j| {
                            let (p, t, b) = stored[j];
                            // The winding flip swapped each triangle's last two vertices.
                            let barycentric = if flip { Vec3::new(b.x, b.z, b.y) } else { b };
                            LandmarkAnchor { triangle: (triangle_offsets[p] + t) as u32, barycentric }
                        })
                    });
                }
            }
        }
    }
    if uses_default_material {
        materials.push(Material::default());
    }
    deformation.anchors = landmark_anchors.as_ref().map(|anchors| {
        let on_vertices = anchors.map(|a| (topology.triangles[a.triangle as usize], a.barycentric));
        anchor_basis(&deformation.base_positions, &deformation.parts, &on_vertices)
    });
    let morph_targets = morph_target_list(&meshes);
    Ok(Avatar {
        source: path.to_path_buf(),
        topology,
        materials,
        textures,
        morph_targets,
        landmark_anchors,
        head_pivot,
        cameras: scene.cameras,
        deformation,
        instances,
    })
}

/// Every target of every mesh the scene uses, by mesh index then target index.
fn morph_target_list(meshes: &[Option<MeshData>]) -> Vec<MorphTarget> {
    meshes
        .iter()
        .enumerate()
        .filter_map(|(m, data)| data.as_ref().map(|d| (m, d)))
        .flat_map(|(mesh, data)| {
            data.target_names.iter().enumerate().map(move |(index, name)| MorphTarget {
                mesh,
                index,
                name: name.clone(),
                blendshape: Blendshape::from_name(name),
            })
        })
        .collect()
}
