//! `avatar::load`: a glTF file → a validated [`Avatar`], flattening every mesh instance of the
//! default scene into world space and precomputing what fast morphing needs.

mod accessor;
mod document;
mod extras;
mod flatten;
mod materials;
mod primitive;
mod scene;

use std::path::Path;

pub(crate) use document::read_glb;

use glam::Vec3;

use super::morph::anchor_basis;
use super::{Avatar, LandmarkAnchor, LoadError, Material, MeshInstance, MorphTarget};
use crate::blendshape::Blendshape;
use flatten::{Flat, Placement};
use primitive::{mesh_label, MeshData};

/// Most mesh instances in the default scene.
pub const MAX_INSTANCES: usize = 16_384;
/// Most triangles once every instance is flattened into world space (about 1.5 GB of vertex and
/// triangle buffers at the limit).
pub const MAX_TRIANGLES: usize = 16 << 20;

/// Loads and validates `path` (see [`crate::avatar::load`]).
///
/// Reading runs under `catch_unwind`: gltf-rs's views unwrap some JSON it does not validate
/// (the known cases are prechecked in `document`), and bad input must never crash the program.
/// The message says so, and the corruption test rejects it, so a caught panic is still a bug.
pub(crate) fn load(path: &Path) -> Result<Avatar, LoadError> {
    let built = std::panic::catch_unwind(|| build(document::open(path)?, path)).unwrap_or_else(|_| {
        Err("malformed glTF made the reader panic (a yanimoji bug: please report)".into())
    });
    built.map_err(|problem| LoadError { path: path.to_path_buf(), problem })
}

/// [`load`] of `bytes` already in memory, as if read from `path` (which names the file in errors
/// and whose folder relative URIs resolve against). The fuzz targets' entry point.
pub(crate) fn load_bytes(bytes: &[u8], path: &Path) -> Result<Avatar, LoadError> {
    let built =
        std::panic::catch_unwind(|| build(document::from_bytes(bytes, path)?, path)).unwrap_or_else(|_| {
            Err("malformed glTF made the reader panic (a yanimoji bug: please report)".into())
        });
    built.map_err(|problem| LoadError { path: path.to_path_buf(), problem })
}

fn build(source: document::Source, path: &Path) -> Result<Avatar, String> {
    let (document, buffers) = (&source.document, &source.buffers);
    let scene = scene::traverse(document)?;
    let (mut materials, textures) = materials::read(document, buffers, &source.base_dir)?;
    let default_material = materials.len();

    let mut meshes: Vec<Option<MeshData>> = (0..document.meshes().len()).map(|_| None).collect();
    let mut flat = Flat::default();
    let mut instances = Vec::new();
    let mut face_mesh: Option<usize> = None;
    let mut landmark_anchors: Option<[LandmarkAnchor; 68]> = None;
    let mut head_pivot = None;

    if scene.meshes.len() > MAX_INSTANCES {
        return Err(format!(
            "the scene places {} mesh instances, more than the {MAX_INSTANCES} accepted",
            scene.meshes.len()
        ));
    }
    for (instance, placed) in scene.meshes.iter().enumerate() {
        let mesh = placed.node.mesh().expect("scene::traverse keeps mesh nodes only");
        let label = mesh_label(&mesh);
        if meshes[mesh.index()].is_none() {
            meshes[mesh.index()] = Some(primitive::read_mesh(&mesh, buffers)?);
        }
        let data = meshes[mesh.index()].as_ref().expect("just read");
        let slots = flatten::slots(&placed.node, data, &label)?;
        let placement = Placement::new(placed.world);
        let mut triangle_offsets = Vec::new();
        let (mut triangles, mut vertices) = (0, 0);
        for (p, prim) in data.primitives.iter().enumerate() {
            triangle_offsets.push(flat.topology.triangles.len());
            flat.add_primitive(
                instance,
                prim,
                &slots,
                &placement,
                default_material,
                &format!("{label} primitive {p}"),
            )?;
            triangles += prim.triangles.len();
            vertices += prim.positions.len();
        }
        // Instancing multiplies a mesh without growing the file: bound what flattening makes.
        if flat.topology.triangles.len() > MAX_TRIANGLES {
            return Err(format!(
                "the scene's instances flatten to more than {MAX_TRIANGLES} triangles (at instance {instance})"
            ));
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
                    head_pivot = extras.head_pivot.map(|p| placed.world.transform_point3(p));
                    landmark_anchors = extras.anchors.as_ref().map(|stored| {
                        std::array::from_fn(|j| {
                            let (p, t, b) = stored[j];
                            // The winding flip swapped each triangle's last two vertices.
                            let barycentric = if placement.flip { Vec3::new(b.x, b.z, b.y) } else { b };
                            LandmarkAnchor { triangle: (triangle_offsets[p] + t) as u32, barycentric }
                        })
                    });
                }
            }
        }
    }
    let Flat { topology, mut deformation, uses_default_material } = flat;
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
