//! Builds small glTF 2.0 files for the avatar tests and the morph bench: a JSON document and one
//! binary buffer, written as .glb, as .gltf with a data URI, or as .gltf + external .bin.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use base64::Engine as _;
use serde_json::{json, Value};

/// A fresh, empty scratch directory named after `tag`, removed with everything in it when the
/// returned guard is dropped, also when the test fails: keep the guard (`let dir = temp_dir(..);`)
/// for as long as the directory is used, through `dir.path()`.
pub fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("yanimoji-avatar-{tag}-{}-", std::process::id()))
        .tempdir()
        .unwrap()
}

/// glTF component types.
pub const U8: u32 = 5121;
pub const U16: u32 = 5123;
pub const U32: u32 = 5125;
pub const F32: u32 = 5126;

/// A glTF document under construction, with scene 0 as the default scene.
pub struct GltfBuilder {
    pub json: Value,
    pub bin: Vec<u8>,
}

impl Default for GltfBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl GltfBuilder {
    pub fn new() -> Self {
        let json = json!({
            "asset": {"version": "2.0", "generator": "yanimoji tests"},
            "scene": 0, "scenes": [{"nodes": []}], "nodes": [], "meshes": [],
            "accessors": [], "bufferViews": [], "buffers": []
        });
        Self { json, bin: Vec::new() }
    }

    /// Appends `value` to the top-level array `key` and returns its index.
    pub fn push(&mut self, key: &str, value: Value) -> usize {
        let root = self.json.as_object_mut().unwrap();
        let array = root.entry(key).or_insert_with(|| json!([])).as_array_mut().unwrap();
        array.push(value);
        array.len() - 1
    }

    /// Adds a node and lists it as a root of scene 0.
    pub fn root_node(&mut self, node: Value) -> usize {
        let index = self.push("nodes", node);
        self.json["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(index));
        index
    }

    /// Appends bytes (4-byte aligned) as a new buffer view.
    pub fn view(&mut self, bytes: &[u8]) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.push("bufferViews", json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}))
    }

    /// A float accessor of `type_` ("SCALAR", "VEC2", "VEC3", "VEC4").
    pub fn floats(&mut self, values: &[f32], type_: &str) -> usize {
        let n = match type_ {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            _ => 4,
        };
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes);
        // min and max per component (the spec requires them on POSITION accessors).
        let column = |c: usize| values.iter().skip(c).step_by(n).copied();
        let min: Vec<f32> = (0..n).map(|c| column(c).fold(f32::INFINITY, f32::min)).collect();
        let max: Vec<f32> = (0..n).map(|c| column(c).fold(f32::NEG_INFINITY, f32::max)).collect();
        let mut accessor =
            json!({"bufferView": view, "componentType": F32, "count": values.len() / n, "type": type_});
        if !values.is_empty() && values.iter().all(|v| v.is_finite()) {
            accessor["min"] = json!(min);
            accessor["max"] = json!(max);
        }
        self.push("accessors", accessor)
    }

    /// A VEC3 float accessor.
    pub fn vec3s(&mut self, values: &[[f32; 3]]) -> usize {
        let flat: Vec<f32> = values.iter().flatten().copied().collect();
        self.floats(&flat, "VEC3")
    }

    /// A SCALAR index accessor with `component` U8, U16 or U32.
    pub fn indices(&mut self, values: &[u32], component: u32) -> usize {
        let bytes: Vec<u8> = match component {
            U8 => values.iter().map(|&v| v as u8).collect(),
            U16 => values.iter().flat_map(|&v| (v as u16).to_le_bytes()).collect(),
            _ => values.iter().flat_map(|&v| v.to_le_bytes()).collect(),
        };
        let view = self.view(&bytes);
        self.push(
            "accessors",
            json!({"bufferView": view, "componentType": component, "count": values.len(), "type": "SCALAR"}),
        )
    }

    /// A sparse VEC3 accessor of `count` elements: zeros (no bufferView) unless `base` is given,
    /// with `values` substituted at `indices` (u16).
    pub fn sparse_vec3s(
        &mut self,
        count: usize,
        base: Option<&[[f32; 3]]>,
        indices: &[u16],
        values: &[[f32; 3]],
    ) -> usize {
        let index_bytes: Vec<u8> = indices.iter().flat_map(|v| v.to_le_bytes()).collect();
        let value_bytes: Vec<u8> = values.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        let index_view = self.view(&index_bytes);
        let value_view = self.view(&value_bytes);
        let mut accessor = json!({
            "componentType": F32, "count": count, "type": "VEC3",
            "sparse": {"count": indices.len(),
                       "indices": {"bufferView": index_view, "componentType": U16},
                       "values": {"bufferView": value_view}}
        });
        if let Some(base) = base {
            let bytes: Vec<u8> = base.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
            accessor["bufferView"] = json!(self.view(&bytes));
        }
        self.push("accessors", accessor)
    }

    fn with_buffer(&self, uri: Option<String>) -> Value {
        let mut json = self.json.clone();
        let mut buffer = json!({"byteLength": self.bin.len()});
        if let Some(uri) = uri {
            buffer["uri"] = json!(uri);
        }
        json["buffers"] = json!([buffer]);
        json
    }

    /// The document as a .glb (JSON chunk padded with spaces, BIN chunk with zeros).
    pub fn glb(&self) -> Vec<u8> {
        let json = serde_json::to_vec(&self.with_buffer(None)).unwrap();
        yanimoji::avatar::glb_bytes(&json, &self.bin)
    }

    /// The document as .gltf text with the buffer in a base64 data URI.
    pub fn gltf_embedded(&self) -> Vec<u8> {
        let encoded = base64::engine::general_purpose::STANDARD.encode(&self.bin);
        let uri = format!("data:application/octet-stream;base64,{encoded}");
        serde_json::to_vec_pretty(&self.with_buffer(Some(uri))).unwrap()
    }

    /// The document as .gltf text referring to the external file `bin_name`, and that file's bytes.
    pub fn gltf_external(&self, bin_name: &str) -> (Vec<u8>, Vec<u8>) {
        (serde_json::to_vec_pretty(&self.with_buffer(Some(bin_name.to_owned()))).unwrap(), self.bin.clone())
    }

    /// Writes the .glb to `dir/name` and returns the path.
    pub fn write_glb(&self, dir: &Path, name: &str) -> PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, self.glb()).unwrap();
        path
    }
}

/// A flat `n × n` grid of quads (2n² triangles) in the XY plane, z = 0, spacing `1/n` over
/// [-0.5, 0.5]², as one mesh with `targets` sparse morph targets (target k moves a band of
/// vertices along +Z) named with the seed's names, and 68 landmark anchors on its triangles.
/// Vertex (i, j) is index `j * (n + 1) + i` at x = i/n − 0.5, y = j/n − 0.5.
pub fn grid_face(n: usize, targets: usize) -> GltfBuilder {
    let side = n + 1;
    let mut gltf = GltfBuilder::new();
    let positions: Vec<[f32; 3]> = (0..side * side)
        .map(|v| [(v % side) as f32 / n as f32 - 0.5, (v / side) as f32 / n as f32 - 0.5, 0.0])
        .collect();
    let normals = vec![[0.0, 0.0, 1.0]; positions.len()];
    let mut indices = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let v = (j * side + i) as u32;
            let s = side as u32;
            indices.extend_from_slice(&[v, v + 1, v + s + 1, v, v + s + 1, v + s]);
        }
    }
    let position_accessor = gltf.vec3s(&positions);
    let normal_accessor = gltf.vec3s(&normals);
    let index_accessor = gltf.indices(&indices, U32);
    let band = positions.len() / targets.max(1);
    let mut target_json = Vec::new();
    for k in 0..targets {
        // A band of vertices, overlapping its neighbours, moved along +Z by up to 1 cm.
        let first = k * band;
        let count = (band * 2).min(positions.len() - first);
        let deltas: Vec<[f32; 3]> = (0..positions.len())
            .map(|v| {
                if v >= first && v < first + count {
                    [0.0, 0.0, 0.01 * (1 + k % 3) as f32]
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        let normal_deltas: Vec<[f32; 3]> = (0..positions.len())
            .map(|v| if v >= first && v < first + count { [0.01, 0.0, 0.0] } else { [0.0; 3] })
            .collect();
        target_json.push(json!({"POSITION": gltf.vec3s(&deltas), "NORMAL": gltf.vec3s(&normal_deltas)}));
    }
    let names: Vec<&str> =
        yanimoji::Blendshape::ALL.iter().cycle().take(targets).map(|b| b.seed_name()).collect();
    let triangle_count = indices.len() / 3;
    let landmarks: Vec<Value> = (0..68)
        .map(|l| json!({"primitive": 0, "triangle": (l * 7919) % triangle_count, "barycentric": [0.25, 0.25, 0.5]}))
        .collect();
    let mesh = gltf.push(
        "meshes",
        json!({
            "name": "Face",
            "primitives": [{"attributes": {"POSITION": position_accessor, "NORMAL": normal_accessor},
                            "indices": index_accessor, "targets": target_json}],
            "extras": {"targetNames": names, "landmarks": landmarks, "headPivot": [0.0, -0.5, -0.1]}
        }),
    );
    gltf.root_node(json!({"mesh": mesh}));
    gltf
}
