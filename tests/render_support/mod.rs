//! Helpers for the render tests: a tiny GLB writer for a quad with an optional morph target.
#![allow(dead_code)]

use std::path::Path;

/// A fresh, empty scratch directory named after `tag`, removed with everything in it when the
/// returned guard is dropped, also when the test fails: keep the guard (`let dir = temp_dir(..);`)
/// for as long as the directory is used, through `dir.path()`.
pub fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("yanimoji-render-{tag}-{}-", std::process::id()))
        .tempdir()
        .unwrap()
}

/// The quad's corners (a 1 m square in the z = 0 plane, facing +Z).
pub const QUAD: [[f32; 3]; 4] = [[-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [-0.5, 0.5, 0.0], [0.5, 0.5, 0.0]];

/// The morph target used by the tests: corner 3 pulled forward and outwards.
pub const DELTA: [[f32; 3]; 4] = [[0.0; 3], [0.0; 3], [0.0; 3], [0.15, 0.1, 0.3]];

fn bounds(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::MAX; 3];
    let mut hi = [f32::MIN; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Writes a GLB with one quad (`positions`), +Z normals, a grey dielectric material and, when
/// `target` is given, one morph target named `target_name`.
pub fn write_quad_glb(path: &Path, positions: [[f32; 3]; 4], target: Option<([[f32; 3]; 4], &str)>) {
    let mut bin: Vec<u8> = Vec::new();
    let push = |bin: &mut Vec<u8>, values: &[[f32; 3]]| {
        for v in values {
            for c in v {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
    };
    push(&mut bin, &positions); // 0..48
    push(&mut bin, &[[0.0, 0.0, 1.0]; 4]); // 48..96
    for i in [0u16, 1, 2, 2, 1, 3] {
        bin.extend_from_slice(&i.to_le_bytes()); // 96..108
    }
    bin.extend_from_slice(&[0, 0, 0, 0]); // pad to 112
    let (plo, phi) = bounds(&positions);
    let mut accessors = vec![
        format!(
            r#"{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":{plo:?},"max":{phi:?}}}"#
        ),
        r#"{"bufferView":1,"componentType":5126,"count":4,"type":"VEC3"}"#.to_string(),
        r#"{"bufferView":2,"componentType":5123,"count":6,"type":"SCALAR"}"#.to_string(),
    ];
    let mut views = vec![
        r#"{"buffer":0,"byteOffset":0,"byteLength":48,"target":34962}"#.to_string(),
        r#"{"buffer":0,"byteOffset":48,"byteLength":48,"target":34962}"#.to_string(),
        r#"{"buffer":0,"byteOffset":96,"byteLength":12,"target":34963}"#.to_string(),
    ];
    let mut targets = String::new();
    let mut extras = String::new();
    if let Some((delta, name)) = target {
        let offset = bin.len();
        push(&mut bin, &delta);
        let (dlo, dhi) = bounds(&delta);
        views.push(format!(r#"{{"buffer":0,"byteOffset":{offset},"byteLength":48,"target":34962}}"#));
        accessors.push(format!(
            r#"{{"bufferView":3,"componentType":5126,"count":4,"type":"VEC3","min":{dlo:?},"max":{dhi:?}}}"#
        ));
        targets = r#","targets":[{"POSITION":3}]"#.to_string();
        extras = format!(r#","weights":[0.0],"extras":{{"targetNames":["{name}"]}}"#);
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}},"indices":2,"material":0{targets}}}]{extras}}}],"materials":[{{"pbrMetallicRoughness":{{"baseColorFactor":[0.6,0.5,0.4,1.0],"metallicFactor":0.0,"roughnessFactor":0.7}}}}],"accessors":[{}],"bufferViews":[{}],"buffers":[{{"byteLength":{}}}]}}"#,
        accessors.join(","),
        views.join(","),
        bin.len()
    );
    std::fs::write(path, yanimoji::avatar::glb_bytes(json.as_bytes(), &bin)).unwrap();
}

/// `QUAD + DELTA`, computed as the glTF morph formula does for weight 1.
pub fn displaced_quad() -> [[f32; 3]; 4] {
    std::array::from_fn(|i| std::array::from_fn(|k| QUAD[i][k] + 1.0 * DELTA[i][k]))
}
