//! The synthetic head written as a `.glb` with morph targets, `targetNames`, 68 `landmarks`
//! anchors and a `headPivot`, so `FaceModel::from_avatar` and `yanimoji synth` can be run end to
//! end on it.

use std::path::Path;

use glam::Vec3;
use serde_json::json;
use yanimoji::Blendshape;

use super::{field, mesh, surface, template, CENTRE, SHAPES};

/// Mesh resolution of the written head.
pub const RINGS: usize = 64;
/// See [`RINGS`].
pub const SEGMENTS: usize = 128;

/// Vertex index of latitude row `i` (1..RINGS) and longitude `j`.
fn vertex(i: usize, j: usize) -> usize {
    (i - 1) * SEGMENTS + j % SEGMENTS
}

/// Triangles, counter-clockwise seen from outside; triangle `2 · vertex(i, j)` starts at (i, j).
pub fn triangles() -> Vec<[u32; 3]> {
    super::triangles(RINGS, SEGMENTS)
}

/// For each of the 68 landmarks, the mesh vertex nearest its template point (not on the last row).
pub fn anchor_vertices() -> [usize; 68] {
    let positions = mesh(RINGS, SEGMENTS).positions;
    template().map(|p| {
        let target = surface(p.x, p.y);
        (0..vertex(RINGS - 1, 0))
            .min_by(|&a, &b| positions[a].distance(target).total_cmp(&positions[b].distance(target)))
            .unwrap()
    })
}

/// Barycentric weights of each anchor in its triangle: inside, not on a vertex (a real avatar's
/// anchors sit inside triangles, and a ray exactly through a shared vertex is a degenerate case).
pub const BARYCENTRIC: [f32; 3] = [0.6, 0.25, 0.15];

/// The anchors' positions on `mesh` (the neutral head of this resolution).
pub fn anchor_points(mesh: &yanimoji::avatar::PosedMesh) -> [Vec3; 68] {
    let tris = triangles();
    anchor_vertices().map(|v| {
        let t = tris[2 * v];
        (0..3).map(|k| mesh.positions[t[k] as usize] * BARYCENTRIC[k]).sum()
    })
}

/// The head pivot written to the file.
pub fn pivot() -> Vec3 {
    CENTRE - Vec3::new(0.0, 0.08, 0.02)
}

fn push_f32s(bin: &mut Vec<u8>, values: impl IntoIterator<Item = f32>) -> (usize, usize) {
    let start = bin.len();
    for v in values {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    (start, bin.len() - start)
}

/// Writes the head to `path`.
pub fn write(path: &Path) {
    let m = mesh(RINGS, SEGMENTS);
    let tris = triangles();
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut vec3_accessor = |bin: &mut Vec<u8>, data: &[Vec3], bounds: bool| {
        let (offset, length) = push_f32s(bin, data.iter().flat_map(|v| v.to_array()));
        views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": length}));
        let mut a = json!({"bufferView": views.len() - 1, "componentType": 5126, "count": data.len(), "type": "VEC3"});
        if bounds {
            let lo = data.iter().copied().fold(Vec3::splat(f32::INFINITY), Vec3::min);
            let hi = data.iter().copied().fold(Vec3::splat(f32::NEG_INFINITY), Vec3::max);
            a["min"] = json!(lo.to_array());
            a["max"] = json!(hi.to_array());
        }
        accessors.push(a);
        accessors.len() - 1
    };
    let position = vec3_accessor(&mut bin, &m.positions, true);
    let normal = vec3_accessor(&mut bin, &m.normals, false);
    let targets: Vec<_> = SHAPES
        .iter()
        .map(|&s| {
            let d: Vec<Vec3> = m.positions.iter().map(|&p| field(s, p)).collect();
            json!({"POSITION": vec3_accessor(&mut bin, &d, true)})
        })
        .collect();
    let start = bin.len();
    for t in &tris {
        for i in t {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    views.push(json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start}));
    accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5125, "count": tris.len() * 3, "type": "SCALAR"}));
    let indices = accessors.len() - 1;
    let landmarks: Vec<_> = anchor_vertices()
        .iter()
        .map(|&v| json!({"primitive": 0, "triangle": 2 * v, "barycentric": BARYCENTRIC}))
        .collect();
    let names: Vec<&str> = SHAPES.iter().map(|s: &Blendshape| s.seed_name()).collect();
    let doc = json!({
        "asset": {"version": "2.0", "generator": "yanimoji face tests"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "head"}],
        "materials": [{"name": "skin"}],
        "meshes": [{
            "name": "face",
            "primitives": [{"attributes": {"POSITION": position, "NORMAL": normal}, "indices": indices, "material": 0, "targets": targets}],
            "weights": vec![0.0; SHAPES.len()],
            "extras": {"targetNames": names, "landmarks": landmarks, "headPivot": pivot().to_array()}
        }],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}]
    });
    let json_bytes = serde_json::to_vec(&doc).unwrap();
    std::fs::write(path, yanimoji::avatar::glb_bytes(&json_bytes, &bin)).unwrap();
}
