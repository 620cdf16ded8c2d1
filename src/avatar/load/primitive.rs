//! One glTF mesh read into mesh-space arrays: each primitive's vertices, triangles and dense morph
//! deltas, plus the mesh's target names, default weights and face extras. All checks happen here.

use glam::{Vec2, Vec3, Vec4};
use gltf::mesh::{Mode, Semantic};

use super::accessor::{read_floats, read_indices};
use super::extras::{self, FaceExtras};

/// One primitive in mesh space.
pub(super) struct PrimitiveData {
    pub positions: Vec<Vec3>,
    /// Unit normals (computed, area-weighted, when the file has none).
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub colors: Vec<Vec4>,
    pub triangles: Vec<[u32; 3]>,
    /// glTF material index; `None` means the default material.
    pub material: Option<usize>,
    /// Per target: position deltas and normal deltas (zeros when the target has none).
    pub targets: Vec<TargetDeltas>,
}

/// One morph target's dense deltas for one primitive.
pub(super) struct TargetDeltas {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
}

/// One mesh in mesh space.
pub(super) struct MeshData {
    pub name: String,
    pub primitives: Vec<PrimitiveData>,
    pub target_names: Vec<String>,
    pub default_weights: Vec<f32>,
    pub face: Option<FaceExtras>,
}

/// `mesh 2 ("Face")`, for messages.
pub(super) fn mesh_label(mesh: &gltf::Mesh<'_>) -> String {
    match mesh.name() {
        Some(name) => format!("mesh {} ({name:?})", mesh.index()),
        None => format!("mesh {}", mesh.index()),
    }
}

/// Reads and checks one mesh.
pub(super) fn read_mesh(mesh: &gltf::Mesh<'_>, buffers: &[Vec<u8>]) -> Result<MeshData, String> {
    let label = mesh_label(mesh);
    let mut primitives = Vec::new();
    for primitive in mesh.primitives() {
        let data = read_primitive(&primitive, buffers)
            .map_err(|e| format!("{label} primitive {}: {e}", primitive.index()))?;
        if let Some(first) = primitives.first().map(|p: &PrimitiveData| p.targets.len()) {
            if first != data.targets.len() {
                return Err(format!(
                    "{label}: primitive 0 has {first} morph targets but primitive {} has {} (glTF requires \
                     the same count in every primitive of a mesh)",
                    primitive.index(),
                    data.targets.len()
                ));
            }
        }
        primitives.push(data);
    }
    let target_count = primitives.first().map_or(0, |p| p.targets.len());
    let extras = extras::parse(mesh.extras()).map_err(|e| format!("{label} extras: {e}"))?;
    let target_names = match extras.target_names {
        Some(names) if names.len() != target_count => {
            return Err(format!(
                "{label}: extras.targetNames has {} names for {target_count} morph targets",
                names.len()
            ))
        }
        Some(names) => names,
        None => (0..target_count).map(|i| format!("target_{i}")).collect(),
    };
    let default_weights = match mesh.weights() {
        Some(w) if w.len() != target_count => {
            return Err(format!("{label}: weights has {} values for {target_count} morph targets", w.len()))
        }
        Some(w) if w.iter().any(|v| !v.is_finite()) => {
            return Err(format!("{label}: weights are not finite"))
        }
        Some(w) => w.to_vec(),
        None => vec![0.0; target_count],
    };
    let face = match extras.face {
        Some(face) => {
            let triangle_counts: Vec<usize> = primitives.iter().map(|p| p.triangles.len()).collect();
            Some(face.check(&triangle_counts).map_err(|e| format!("{label} extras: {e}"))?)
        }
        None => None,
    };
    Ok(MeshData {
        name: mesh.name().unwrap_or_default().to_owned(),
        primitives,
        target_names,
        default_weights,
        face,
    })
}

fn vec3s(flat: &[f32]) -> Vec<Vec3> {
    flat.chunks_exact(3).map(Vec3::from_slice).collect()
}

fn read_primitive(primitive: &gltf::Primitive<'_>, buffers: &[Vec<u8>]) -> Result<PrimitiveData, String> {
    let mode = primitive.mode();
    if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
        return Err(format!(
            "mode {mode:?} is not a triangle mode (points and lines cannot be morphed faces)"
        ));
    }
    let position_accessor = primitive.get(&Semantic::Positions).ok_or("has no POSITION attribute")?;
    let positions = vec3s(&read_floats(&position_accessor, buffers, &[3], "POSITION")?);
    let count = positions.len();
    let with_count = |accessor: &gltf::Accessor<'_>, what: &str| {
        if accessor.count() == count {
            Ok(())
        } else {
            Err(format!(
                "{what} accessor {} has {} elements, POSITION has {count}",
                accessor.index(),
                accessor.count()
            ))
        }
    };
    let indices = match primitive.indices() {
        Some(accessor) => read_indices(&accessor, buffers)?,
        None => (0..count as u32).collect(),
    };
    if let Some(bad) = indices.iter().position(|&i| i as usize >= count) {
        return Err(format!("index {bad} is {}, out of range for {count} vertices", indices[bad]));
    }
    let triangles = triangulate(mode, &indices)?;
    let normals = match primitive.get(&Semantic::Normals) {
        Some(accessor) => {
            with_count(&accessor, "NORMAL")?;
            vec3s(&read_floats(&accessor, buffers, &[3], "NORMAL")?)
                .into_iter()
                .map(Vec3::normalize_or_zero)
                .collect()
        }
        None => smooth_normals(&positions, &triangles),
    };
    let uvs = match primitive.get(&Semantic::TexCoords(0)) {
        Some(accessor) => {
            with_count(&accessor, "TEXCOORD_0")?;
            read_floats(&accessor, buffers, &[2], "TEXCOORD_0")?
                .chunks_exact(2)
                .map(Vec2::from_slice)
                .collect()
        }
        None => vec![Vec2::ZERO; count],
    };
    let colors = match primitive.get(&Semantic::Colors(0)) {
        Some(accessor) => {
            with_count(&accessor, "COLOR_0")?;
            let n = accessor.dimensions().multiplicity();
            let flat = read_floats(&accessor, buffers, &[3, 4], "COLOR_0")?;
            flat.chunks_exact(n)
                .map(|c| if n == 3 { Vec3::from_slice(c).extend(1.0) } else { Vec4::from_slice(c) })
                .collect()
        }
        None => vec![Vec4::ONE; count],
    };
    let has_normals = primitive.get(&Semantic::Normals).is_some();
    let mut targets = Vec::new();
    for (t, target) in primitive.morph_targets().enumerate() {
        let read = |accessor: Option<gltf::Accessor<'_>>, what: &str| -> Result<Vec<Vec3>, String> {
            match accessor {
                Some(a) => {
                    with_count(&a, what)?;
                    Ok(vec3s(&read_floats(&a, buffers, &[3], what)?))
                }
                None => Ok(vec![Vec3::ZERO; count]),
            }
        };
        let label = format!("morph target {t}");
        let delta_positions = read(target.positions(), &format!("{label} POSITION"))?;
        let delta_normals = if has_normals {
            read(target.normals(), &format!("{label} NORMAL"))?
        } else {
            // No NORMAL in the file: the base normals were computed, so the target's are too,
            // from its fully applied shape; blending the difference keeps shading plausible.
            let moved: Vec<Vec3> = positions.iter().zip(&delta_positions).map(|(p, d)| *p + *d).collect();
            smooth_normals(&moved, &triangles).iter().zip(&normals).map(|(m, n)| *m - *n).collect()
        };
        targets.push(TargetDeltas { positions: delta_positions, normals: delta_normals });
    }
    Ok(PrimitiveData {
        positions,
        normals,
        uvs,
        colors,
        triangles,
        material: primitive.material().index(),
        targets,
    })
}

/// Triangle lists from triangle lists, strips and fans (glTF 2.0 §3.7.2.1 topology formulas).
fn triangulate(mode: Mode, indices: &[u32]) -> Result<Vec<[u32; 3]>, String> {
    let n = indices.len();
    Ok(match mode {
        Mode::Triangles => {
            if n % 3 != 0 {
                return Err(format!("{n} indices is not a multiple of 3 for TRIANGLES"));
            }
            indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
        }
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [indices[i], indices[i + 1], indices[i + 2]]
                } else {
                    [indices[i], indices[i + 2], indices[i + 1]]
                }
            })
            .collect(),
        _ => (0..n.saturating_sub(2)).map(|i| [indices[i + 1], indices[i + 2], indices[0]]).collect(),
    })
}

/// Smooth normals: each vertex gets the sum of its triangles' cross products (whose length is
/// twice the area, so the sum is area-weighted), normalized; zero for unused vertices.
fn smooth_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut sums = vec![Vec3::ZERO; positions.len()];
    for &[a, b, c] in triangles {
        let (pa, pb, pc) = (positions[a as usize], positions[b as usize], positions[c as usize]);
        let face = (pb - pa).cross(pc - pa);
        for v in [a, b, c] {
            sums[v as usize] += face;
        }
    }
    sums.into_iter().map(Vec3::normalize_or_zero).collect()
}
