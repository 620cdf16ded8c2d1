//! Damaged avatars at many offsets: every byte flip at a stride and every truncation length at a
//! stride must give a `LoadError` or a successful load, never a panic (the test harness would
//! report a panic as a failure, and so would an abort).

mod avatar_support;

use std::path::Path;

use avatar_support::{grid_face, temp_dir, GltfBuilder};
use serde_json::json;
use yanimoji::avatar::{self, MorphWeights};
use yanimoji::Weights;

/// A small face with landmarks, a sparse target and an embedded PNG texture: every loader path.
fn sample() -> GltfBuilder {
    let mut gltf = grid_face(3, 3);
    let sparse = gltf.sparse_vec3s(16, None, &[1, 5], &[[0.0, 0.1, 0.0], [0.0, 0.0, 0.2]]);
    gltf.json["meshes"][0]["primitives"][0]["targets"][2]["POSITION"] = json!(sparse);
    let mut png = Vec::new();
    image::RgbaImage::from_raw(1, 1, vec![200, 100, 50, 255])
        .unwrap()
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let view = gltf.view(&png);
    gltf.push("images", json!({"bufferView": view, "mimeType": "image/png"}));
    gltf.push("textures", json!({"source": 0}));
    gltf.push("materials", json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}));
    gltf.json["meshes"][0]["primitives"][0]["material"] = json!(0);
    gltf
}

/// Loads `bytes` from `path`; when it loads, morphing must work too.
fn try_load(path: &Path, bytes: &[u8]) -> bool {
    std::fs::write(path, bytes).unwrap();
    match avatar::load(path) {
        Ok(avatar) => {
            let weights = MorphWeights::from(Weights::from_array([0.5; 51]));
            let _ = avatar.morph(&weights);
            let _ = avatar.morph_anchors(&weights);
            true
        }
        Err(e) => {
            let message = e.to_string();
            assert!(message.contains(&*path.to_string_lossy()), "{message}");
            assert!(!message.contains("panic"), "a panic was caught, not prevented: {message}");
            false
        }
    }
}

fn damage(path: &Path, original: &[u8], stride: usize) -> (usize, usize) {
    assert!(try_load(path, original), "the undamaged file loads");
    let (mut loaded, mut failed) = (0, 0);
    for offset in (0..original.len()).step_by(stride) {
        for flip in [0x01u8, 0x80, 0xff] {
            let mut bytes = original.to_vec();
            bytes[offset] ^= flip;
            if try_load(path, &bytes) {
                loaded += 1;
            } else {
                failed += 1;
            }
        }
    }
    for length in (0..original.len()).step_by(stride) {
        if try_load(path, &original[..length]) {
            loaded += 1;
        } else {
            failed += 1;
        }
    }
    (loaded, failed)
}

#[test]
fn a_damaged_glb_never_panics() {
    let dir = temp_dir("corrupt-glb");
    let bytes = sample().glb();
    let (loaded, failed) = damage(&dir.path().join("damaged.glb"), &bytes, 7);
    // Flips inside vertex data load fine; header, JSON and index damage must fail. Both happen.
    assert!(loaded > 0 && failed > 0, "loaded {loaded}, failed {failed}");
}

#[test]
fn a_damaged_gltf_json_never_panics() {
    let dir = temp_dir("corrupt-gltf");
    let bytes = sample().gltf_embedded();
    let (loaded, failed) = damage(&dir.path().join("damaged.gltf"), &bytes, 13);
    assert!(loaded > 0 && failed > 0, "loaded {loaded}, failed {failed}");
}
