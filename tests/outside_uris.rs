//! glTF buffer URIs outside the avatar's folder (`..`, absolute paths) are refused with a
//! message naming `--allow-outside-uris`, and read when it is given.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::temp_dir;

fn yanimoji(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).output().unwrap()
}

/// A triangle `.gltf` in `dir/inner/` whose buffer URI is `uri`, its buffer written at `bin`.
fn triangle_with_buffer_at(dir: &Path, uri: &str, bin: &Path) -> std::path::PathBuf {
    let mut bytes = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(bin, &bytes).unwrap();
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "buffers": [{"byteLength": 36, "uri": uri}],
    });
    let inner = dir.join("inner");
    std::fs::create_dir_all(&inner).unwrap();
    let path = inner.join("up.gltf");
    std::fs::write(&path, gltf.to_string()).unwrap();
    path
}

#[test]
fn outside_uris_need_the_flag() {
    let dir = temp_dir("outside-uris");
    let outside = dir.path().join("outside.bin");
    let absolute = outside.to_str().unwrap().to_owned();
    for uri in ["../outside.bin", absolute.as_str()] {
        let gltf = triangle_with_buffer_at(dir.path(), uri, &outside);
        let gltf = gltf.to_str().unwrap();
        let refused = yanimoji(&["avatar", "info", gltf]);
        assert_eq!(refused.status.code(), Some(2), "{uri}");
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert!(stderr.contains("--allow-outside-uris") && stderr.contains("up.gltf"), "{uri}: {stderr}");
        let allowed = yanimoji(&["avatar", "info", "--allow-outside-uris", gltf]);
        assert!(allowed.status.success(), "{uri}: {}", String::from_utf8_lossy(&allowed.stderr));
        // Global: before the command too.
        let allowed = yanimoji(&["--allow-outside-uris", "avatar", "info", gltf]);
        assert!(allowed.status.success(), "{uri}: {}", String::from_utf8_lossy(&allowed.stderr));
    }
}
