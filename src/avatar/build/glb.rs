//! Serialises the built avatar as a binary glTF 2.0 file (`.glb`) with `gltf::json` structs:
//! one mesh, one primitive per part, 51 sparse morph targets on every primitive, metallic-
//! roughness materials, and the face mesh's `extras` (target names, landmarks, head pivot).

use gltf::json::{self, accessor, buffer, mesh, validation::Checked, validation::USize64, Index};

use super::anchors::Anchor;
use super::model::{BuiltPart, SparseDelta};

/// What goes into the file besides the parts.
pub struct Extras<'a> {
    /// The 51 seed names, seed order.
    pub target_names: Vec<&'static str>,
    /// The 68 anchors.
    pub landmarks: &'a [Anchor],
    /// Neck pivot, model space.
    pub head_pivot: [f32; 3],
}

/// Linear base colour and roughness of each part's material, by part name.
fn material(name: &str) -> ([f32; 4], f32) {
    match name {
        // sRGB (224, 172, 145) in linear light.
        "skin" => ([0.745, 0.413, 0.283, 1.0], 0.55),
        "brows" => ([0.045, 0.025, 0.015, 1.0], 0.8),
        "sclera" => ([0.82, 0.8, 0.77, 1.0], 0.25),
        "iris" => ([0.05, 0.12, 0.22, 1.0], 0.3),
        "pupil" => ([0.005, 0.005, 0.005, 1.0], 0.2),
        _ => ([0.16, 0.015, 0.02, 1.0], 0.6),
    }
}

/// Whether an accessor states its `min`/`max` (glTF requires them on positions).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum MinMax {
    /// Bounds written.
    Written,
    /// No bounds.
    Omitted,
}

#[derive(Default)]
struct Writer {
    root: json::Root,
    bin: Vec<u8>,
}

impl Writer {
    fn view(&mut self, bytes: &[u8], target: Option<buffer::Target>) -> Index<buffer::View> {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.root.push(buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Checked::Valid),
            extensions: None,
            extras: Default::default(),
        })
    }

    fn vec3s(&mut self, values: &[glam::Vec3], bounds_of: MinMax) -> Index<json::Accessor> {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_array()).flat_map(f32::to_le_bytes).collect();
        let view = self.view(&bytes, Some(buffer::Target::ArrayBuffer));
        let (min, max) = if bounds_of == MinMax::Written { bounds(values) } else { (None, None) };
        self.root.push(accessor_of(Some(view), values.len(), accessor::Type::Vec3, min, max, None))
    }

    fn sparse_vec3s(
        &mut self,
        count: usize,
        indices: &[u32],
        values: &[glam::Vec3],
        bounds_of: MinMax,
    ) -> Index<json::Accessor> {
        let (index_bytes, index_type): (Vec<u8>, _) = if count <= usize::from(u16::MAX) {
            (indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect(), accessor::ComponentType::U16)
        } else {
            (indices.iter().flat_map(|&i| i.to_le_bytes()).collect(), accessor::ComponentType::U32)
        };
        let index_view = self.view(&index_bytes, None);
        let value_bytes: Vec<u8> =
            values.iter().flat_map(|v| v.to_array()).flat_map(f32::to_le_bytes).collect();
        let value_view = self.view(&value_bytes, None);
        let (min, max) = if bounds_of == MinMax::Written {
            let mut all = values.to_vec();
            if indices.len() < count {
                all.push(glam::Vec3::ZERO);
            }
            bounds(&all)
        } else {
            (None, None)
        };
        let sparse = accessor::sparse::Sparse {
            count: USize64::from(indices.len()),
            indices: accessor::sparse::Indices {
                buffer_view: index_view,
                byte_offset: USize64(0),
                component_type: Checked::Valid(accessor::IndexComponentType(index_type)),
                extensions: None,
                extras: Default::default(),
            },
            values: accessor::sparse::Values {
                buffer_view: value_view,
                byte_offset: USize64(0),
                extensions: None,
                extras: Default::default(),
            },
            extensions: None,
            extras: Default::default(),
        };
        self.root.push(accessor_of(None, count, accessor::Type::Vec3, min, max, Some(sparse)))
    }

    fn target(&mut self, count: usize, delta: &SparseDelta) -> mesh::MorphTarget {
        // A sparse accessor needs at least one entry: a target that leaves the part still stores
        // one explicit zero.
        let fallback = SparseDelta {
            indices: vec![0],
            positions: vec![glam::Vec3::ZERO],
            normals: vec![glam::Vec3::ZERO],
        };
        let delta = if delta.indices.is_empty() { &fallback } else { delta };
        let positions = self.sparse_vec3s(count, &delta.indices, &delta.positions, MinMax::Written);
        let normals = self.sparse_vec3s(count, &delta.indices, &delta.normals, MinMax::Omitted);
        mesh::MorphTarget { positions: Some(positions), normals: Some(normals), tangents: None }
    }
}

fn bounds(values: &[glam::Vec3]) -> (Option<json::Value>, Option<json::Value>) {
    let first = values.first().copied().unwrap_or_default();
    let (lo, hi) = values.iter().fold((first, first), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    (Some(json::Value::from(lo.to_array().to_vec())), Some(json::Value::from(hi.to_array().to_vec())))
}

fn accessor_of(
    view: Option<Index<buffer::View>>,
    count: usize,
    type_: accessor::Type,
    min: Option<json::Value>,
    max: Option<json::Value>,
    sparse: Option<accessor::sparse::Sparse>,
) -> json::Accessor {
    json::Accessor {
        buffer_view: view,
        byte_offset: None,
        count: USize64::from(count),
        component_type: Checked::Valid(accessor::GenericComponentType(accessor::ComponentType::F32)),
        extensions: None,
        extras: Default::default(),
        type_: Checked::Valid(type_),
        min,
        max,
        name: None,
        normalized: false,
        sparse,
    }
}

/// The `.glb` bytes of the parts.
#[must_use]
pub fn to_glb(parts: &[BuiltPart], extras: &Extras<'_>) -> Vec<u8> {
    let mut w = Writer::default();
    w.root.asset = json::Asset { generator: Some("yanimoji avatar build".into()), ..Default::default() };
    let mut primitives = Vec::new();
    for part in parts {
        let (base_color, roughness) = material(part.name);
        let material = w.root.push(json::Material {
            name: Some(part.name.into()),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor(base_color),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(roughness),
                ..Default::default()
            },
            ..Default::default()
        });
        let count = part.positions.len();
        let mut attributes = std::collections::BTreeMap::new();
        attributes
            .insert(Checked::Valid(mesh::Semantic::Positions), w.vec3s(&part.positions, MinMax::Written));
        attributes.insert(Checked::Valid(mesh::Semantic::Normals), w.vec3s(&part.normals, MinMax::Omitted));
        if let Some(colors) = &part.colors {
            attributes.insert(Checked::Valid(mesh::Semantic::Colors(0)), w.vec3s(colors, MinMax::Omitted));
        }
        let index_bytes: Vec<u8> =
            part.triangles.iter().flatten().flat_map(|&i| (i as u16).to_le_bytes()).collect();
        assert!(count <= usize::from(u16::MAX), "parts stay under 65535 vertices");
        let index_view = w.view(&index_bytes, Some(buffer::Target::ElementArrayBuffer));
        let mut indices =
            accessor_of(Some(index_view), part.triangles.len() * 3, accessor::Type::Scalar, None, None, None);
        indices.component_type = Checked::Valid(accessor::GenericComponentType(accessor::ComponentType::U16));
        let indices = w.root.push(indices);
        let targets = part.targets.iter().map(|t| w.target(count, t)).collect();
        primitives.push(mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(indices),
            material: Some(material),
            mode: Checked::Valid(mesh::Mode::Triangles),
            targets: Some(targets),
        });
    }
    let landmarks: Vec<serde_json::Value> = extras
        .landmarks
        .iter()
        .map(|a| serde_json::json!({"primitive": a.primitive, "triangle": a.triangle, "barycentric": a.barycentric}))
        .collect();
    let mesh_extras = serde_json::json!({
        "targetNames": extras.target_names,
        "landmarks": landmarks,
        "headPivot": extras.head_pivot,
    });
    let raw = serde_json::value::RawValue::from_string(mesh_extras.to_string()).expect("valid JSON");
    let mesh = w.root.push(json::Mesh {
        extensions: None,
        extras: Some(raw),
        name: Some("yanimoji-head".into()),
        primitives,
        weights: Some(vec![0.0; extras.target_names.len()]),
    });
    let node = w.root.push(json::Node {
        mesh: Some(mesh),
        name: Some("yanimoji-head".into()),
        ..Default::default()
    });
    let scene = w.root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: None,
        nodes: vec![node],
    });
    w.root.scene = Some(scene);
    while w.bin.len() % 4 != 0 {
        w.bin.push(0);
    }
    w.root.push(json::Buffer {
        byte_length: USize64::from(w.bin.len()),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    let json_bytes = json::serialize::to_vec(&w.root).expect("glTF JSON serialises");
    crate::avatar::glb_bytes(&json_bytes, &w.bin)
}
