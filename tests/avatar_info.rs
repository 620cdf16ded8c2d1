//! `yanimoji avatar info`: its JSON fields, the observability table worked out by hand, and exit
//! code 2 with the file named on bad input.

mod avatar_support;

use std::process::Command;

use avatar_support::{grid_face, temp_dir};
use serde_json::{json, Value};
use yanimoji::avatar::observability::{observability, ObservabilityClass};
use yanimoji::avatar::{self};
use yanimoji::Blendshape;

/// A 4 × 4 grid face (side 1 m) whose 68 anchors sit on vertices: anchor 36 at vertex 0
/// (−0.5, −0.5), anchor 45 at vertex 4 (0.5, −0.5), so IOD = 1 m; every other anchor at vertex 12.
/// Target 0 (EyeBlink_L) moves vertex 0 by 0.2 m; target 1 (an unmapped "wiggle") moves vertex 12
/// by 0.001 m; target 2 (ARKit "jawOpen") moves vertex 4 by 0.04 m.
fn face() -> avatar_support::GltfBuilder {
    let mut gltf = grid_face(4, 3);
    // Triangle 2k is (v, v+1, v+6) for quad k = j*4 + i with v = j*5 + i; quads 0 and 3 hold vertices 0 and 4.
    let landmarks: Vec<Value> = (0..68)
        .map(|l| match l {
            36 => json!({"primitive": 0, "triangle": 0, "barycentric": [1.0, 0.0, 0.0]}),
            45 => json!({"primitive": 0, "triangle": 6, "barycentric": [0.0, 1.0, 0.0]}),
            // Quad 10 (i = 2, j = 2) starts at vertex 12.
            _ => json!({"primitive": 0, "triangle": 20, "barycentric": [1.0, 0.0, 0.0]}),
        })
        .collect();
    let moved = |gltf: &mut avatar_support::GltfBuilder, vertex: usize, dz: f32| {
        let deltas: Vec<[f32; 3]> =
            (0..25).map(|v| if v == vertex { [0.0, 0.0, dz] } else { [0.0; 3] }).collect();
        json!({"POSITION": gltf.vec3s(&deltas)})
    };
    let targets = json!([moved(&mut gltf, 0, 0.2), moved(&mut gltf, 12, 0.001), moved(&mut gltf, 4, 0.04)]);
    let mesh = &mut gltf.json["meshes"][0];
    mesh["primitives"][0]["targets"] = targets;
    mesh["extras"]["landmarks"] = json!(landmarks);
    mesh["extras"]["targetNames"] = json!(["EyeBlink_L", "wiggle", "jawOpen"]);
    gltf
}

#[test]
fn observability_is_anchor_displacement_per_interocular_distance() {
    let dir = temp_dir("observability");
    let avatar = avatar::load(&face().write_glb(dir.path(), "face.glb")).unwrap();
    let table = observability(&avatar).unwrap();
    assert!((table.interocular_distance_m - 1.0).abs() < 1e-6);
    let labels: Vec<&str> = table.rows.iter().map(|r| r.label.as_str()).collect();
    assert_eq!(labels, ["EyeBlink_L", "JawOpen", "wiggle"], "sorted strongest first");
    let [blink, jaw, wiggle] = [&table.rows[0], &table.rows[1], &table.rows[2]];
    // One anchor moves 0.2: max 0.2, RMS sqrt(0.04 / 68).
    assert!((blink.max_iod - 0.2).abs() < 1e-6 && (blink.rms_iod - (0.04f32 / 68.0).sqrt()).abs() < 1e-6);
    assert_eq!(blink.class, ObservabilityClass::Strong);
    assert_eq!((jaw.class, jaw.blendshape), (ObservabilityClass::Moderate, Some(Blendshape::JawOpen)));
    // 66 anchors share vertex 12: RMS = 0.001 · sqrt(66/68).
    assert!((wiggle.rms_iod - 0.001 * (66.0f32 / 68.0).sqrt()).abs() < 1e-7);
    assert_eq!((wiggle.class, wiggle.target_index), (ObservabilityClass::Unobservable, Some(1)));
    assert_eq!(table.missing.len(), 49);
}

#[test]
fn info_json_lists_triangles_targets_anchors_and_the_table() {
    let dir = temp_dir("info-json");
    let path = face().write_glb(dir.path(), "face.glb");
    let output = Command::new(env!("CARGO_BIN_EXE_yanimoji"))
        .args(["avatar", "info", "--json"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let info: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(info["triangles"], 32);
    assert_eq!(info["landmark_anchors"], 68);
    assert_eq!(
        info["morph_targets"][1],
        json!({"mesh": 0, "index": 1, "name": "wiggle", "blendshape": null})
    );
    assert_eq!(info["morph_targets"][2]["blendshape"], "JawOpen");
    assert_eq!(info["observability"]["rows"][0]["class"], "S");

    let text =
        Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(["avatar", "info"]).arg(&path).output().unwrap();
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(text.contains("S ≥ 0.1, M ≥ 0.03, W ≥ 0.005, U below"), "{text}");
}

#[test]
fn info_on_a_bad_file_exits_2_and_names_it() {
    let dir = temp_dir("info-bad");
    let path = dir.path().join("broken.glb");
    std::fs::write(&path, b"glTF\x02\0\0\0\xff\xff\0\0").unwrap();
    let output =
        Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(["avatar", "info"]).arg(&path).output().unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("broken.glb") && stderr.contains("truncated .glb"), "{stderr}");
}
