//! Bad avatars: each gives a `LoadError` naming the file and the problem, never a panic.

mod avatar_support;

use std::path::Path;

use avatar_support::{grid_face, temp_dir, GltfBuilder, U16};
use serde_json::json;
use yanimoji::avatar;

const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// Loads `path`, expects an error, and checks the message names the file and contains `problem`.
fn expect_error(path: &Path, problem: &str) {
    let message = match avatar::load(path) {
        Ok(_) => panic!("{} loaded, expected an error about {problem:?}", path.display()),
        Err(e) => e.to_string(),
    };
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(message.contains(name.as_ref()), "message does not name the file: {message}");
    assert!(message.contains(problem), "expected {problem:?} in: {message}");
}

/// A one-triangle document; `edit` changes it before writing.
fn triangle(edit: impl FnOnce(&mut GltfBuilder, usize)) -> GltfBuilder {
    let mut gltf = GltfBuilder::new();
    let position = gltf.vec3s(&TRIANGLE);
    let mesh =
        gltf.push("meshes", json!({"name": "Face", "primitives": [{"attributes": {"POSITION": position}}]}));
    gltf.root_node(json!({"mesh": mesh}));
    edit(&mut gltf, mesh);
    gltf
}

#[test]
fn missing_file_and_not_gltf() {
    let dir = temp_dir("bad-basic");
    expect_error(&dir.path().join("nope.glb"), "cannot read the file");
    std::fs::write(dir.path().join("junk.gltf"), b"hello, world").unwrap();
    expect_error(&dir.path().join("junk.gltf"), "not valid glTF JSON");
}

#[test]
fn truncated_glb() {
    let dir = temp_dir("bad-truncated");
    let bytes = grid_face(3, 2).glb();
    std::fs::write(dir.path().join("short.glb"), &bytes[..bytes.len() - 10]).unwrap();
    expect_error(&dir.path().join("short.glb"), "truncated .glb");
    std::fs::write(dir.path().join("header.glb"), &bytes[..7]).unwrap();
    expect_error(&dir.path().join("header.glb"), "truncated .glb");
}

#[test]
fn missing_buffer_file() {
    let dir = temp_dir("bad-buffer");
    let (text, _) = triangle(|_, _| {}).gltf_external("gone.bin");
    std::fs::write(dir.path().join("lonely.gltf"), text).unwrap();
    expect_error(&dir.path().join("lonely.gltf"), "cannot read external file");
    expect_error(&dir.path().join("lonely.gltf"), "gone.bin");
}

#[test]
fn short_buffer_file() {
    let dir = temp_dir("bad-short-buffer");
    let (text, bin) = triangle(|_, _| {}).gltf_external("short.bin");
    std::fs::write(dir.path().join("short.gltf"), text).unwrap();
    std::fs::write(dir.path().join("short.bin"), &bin[..bin.len() / 2]).unwrap();
    expect_error(&dir.path().join("short.gltf"), "fewer than its byteLength");
}

#[test]
fn accessor_out_of_range() {
    let dir = temp_dir("bad-accessor");
    let gltf = triangle(|g, _| g.json["accessors"][0]["count"] = json!(4));
    expect_error(&gltf.write_glb(dir.path(), "count.glb"), "run past the end of bufferView");
    let gltf = triangle(|g, _| g.json["accessors"][0]["byteOffset"] = json!(8));
    expect_error(&gltf.write_glb(dir.path(), "offset.glb"), "run past the end of bufferView");
    let gltf = triangle(|g, _| g.json["bufferViews"][0]["byteLength"] = json!(4000));
    expect_error(&gltf.write_glb(dir.path(), "view.glb"), "runs past the end of buffer");
}

#[test]
fn index_out_of_range() {
    let dir = temp_dir("bad-index");
    let gltf = triangle(|g, mesh| {
        let indices = g.indices(&[0, 1, 3], U16);
        g.json["meshes"][mesh]["primitives"][0]["indices"] = json!(indices);
    });
    expect_error(&gltf.write_glb(dir.path(), "index.glb"), "index 2 is 3, out of range for 3 vertices");
}

#[test]
fn nan_and_infinite_positions() {
    let dir = temp_dir("bad-nan");
    for (name, value) in [("nan.glb", f32::NAN), ("inf.glb", f32::INFINITY)] {
        let mut gltf = GltfBuilder::new();
        let position = gltf.vec3s(&[[0.0, 0.0, 0.0], [value, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        gltf.json["accessors"][position]["min"] = json!([0.0, 0.0, 0.0]);
        gltf.json["accessors"][position]["max"] = json!([1.0, 1.0, 0.0]);
        let mesh = gltf.push("meshes", json!({"primitives": [{"attributes": {"POSITION": position}}]}));
        gltf.root_node(json!({"mesh": mesh}));
        expect_error(&gltf.write_glb(dir.path(), name), "POSITION accessor 0: element 1 is not finite");
    }
}

#[test]
fn morph_target_counts_differ_between_primitives() {
    let dir = temp_dir("bad-targets");
    let mut gltf = GltfBuilder::new();
    let position = gltf.vec3s(&TRIANGLE);
    let delta = gltf.vec3s(&[[0.0, 0.0, 1.0]; 3]);
    let mesh = gltf.push(
        "meshes",
        json!({"name": "Face", "primitives": [
            {"attributes": {"POSITION": position}, "targets": [{"POSITION": delta}, {"POSITION": delta}]},
            {"attributes": {"POSITION": position}, "targets": [{"POSITION": delta}]}]}),
    );
    gltf.root_node(json!({"mesh": mesh}));
    expect_error(
        &gltf.write_glb(dir.path(), "targets.glb"),
        "mesh 0 (\"Face\"): primitive 0 has 2 morph targets but primitive 1 has 1",
    );
}

#[test]
fn points_and_lines_are_rejected_by_mesh_and_primitive() {
    let dir = temp_dir("bad-mode");
    for (name, mode) in [("points.glb", 0), ("lines.glb", 1)] {
        let gltf = triangle(|g, mesh| g.json["meshes"][mesh]["primitives"][0]["mode"] = json!(mode));
        expect_error(&gltf.write_glb(dir.path(), name), "mesh 0 (\"Face\") primitive 0: mode");
        expect_error(&dir.path().join(name), "is not a triangle mode");
    }
}

#[test]
fn names_and_weights_that_do_not_match_the_targets() {
    let dir = temp_dir("bad-names");
    let with_target = |edit: &dyn Fn(&mut GltfBuilder, usize)| {
        triangle(|g, mesh| {
            let delta = g.vec3s(&[[0.0, 0.0, 1.0]; 3]);
            g.json["meshes"][mesh]["primitives"][0]["targets"] = json!([{"POSITION": delta}]);
            edit(g, mesh);
        })
    };
    let gltf = with_target(&|g, mesh| g.json["meshes"][mesh]["extras"] = json!({"targetNames": ["a", "b"]}));
    expect_error(&gltf.write_glb(dir.path(), "names.glb"), "targetNames has 2 names for 1 morph targets");
    let gltf = with_target(&|g, mesh| g.json["meshes"][mesh]["weights"] = json!([0.5, 0.5]));
    expect_error(&gltf.write_glb(dir.path(), "mesh-weights.glb"), "weights has 2 values for 1 morph targets");
    let gltf = with_target(&|g, _| g.json["nodes"][0]["weights"] = json!([0.5, 0.5, 0.1]));
    expect_error(&gltf.write_glb(dir.path(), "node-weights.glb"), "node 0: weights has 3 values");
}

#[test]
fn bad_landmark_anchors() {
    let dir = temp_dir("bad-landmarks");
    type Edit = dyn Fn(&mut serde_json::Value);
    let cases: [(&str, &Edit, &str); 5] = [
        ("count.glb", &|l| drop(l.as_array_mut().unwrap().pop()), "landmarks has 67 entries, expected 68"),
        (
            "triangle.glb",
            &|l| l[5]["triangle"] = json!(1_000_000),
            "landmarks[5].triangle 1000000 is out of range",
        ),
        ("primitive.glb", &|l| l[7]["primitive"] = json!(3), "landmarks[7].primitive 3 is out of range"),
        (
            "sum.glb",
            &|l| l[9]["barycentric"] = json!([0.5, 0.5, 0.5]),
            "landmarks[9].barycentric sums to 1.5",
        ),
        ("nan.glb", &|l| l[2]["barycentric"] = json!([0.5, "x", 0.5]), "landmarks[2].barycentric"),
    ];
    for (name, edit, problem) in cases {
        let mut gltf = grid_face(3, 2);
        edit(&mut gltf.json["meshes"][0]["extras"]["landmarks"]);
        expect_error(&gltf.write_glb(dir.path(), name), problem);
    }
    let mut gltf = grid_face(3, 2);
    gltf.json["meshes"][0]["extras"]["headPivot"] = json!([0.0, 1.0]);
    expect_error(&gltf.write_glb(dir.path(), "pivot.glb"), "headPivot");
}

#[test]
fn sparse_index_out_of_range() {
    let dir = temp_dir("bad-sparse");
    let gltf = triangle(|g, mesh| {
        let delta = g.sparse_vec3s(3, None, &[7], &[[0.0, 0.0, 1.0]]);
        g.json["meshes"][mesh]["primitives"][0]["targets"] = json!([{"POSITION": delta}]);
    });
    expect_error(&gltf.write_glb(dir.path(), "sparse.glb"), "sparse index 7 is out of range");
}

#[test]
fn node_cycles_and_shared_children() {
    let dir = temp_dir("bad-cycle");
    let gltf = triangle(|g, _| {
        g.json["nodes"][0]["children"] = json!([1]);
        g.push("nodes", json!({"children": [0]}));
    });
    expect_error(&gltf.write_glb(dir.path(), "cycle.glb"), "node 0 is reached twice");
}

#[test]
fn camera_without_its_projection() {
    let dir = temp_dir("bad-camera");
    let gltf = triangle(|g, _| {
        g.push("cameras", json!({"type": "perspective", "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0}}));
        g.root_node(json!({"camera": 0}));
    });
    expect_error(
        &gltf.write_glb(dir.path(), "camera.glb"),
        "camera 0: its type's projection object is missing",
    );
    let gltf = triangle(|g, _| {
        g.push("cameras", json!({"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.01}}));
        g.root_node(json!({"camera": 0, "scale": [1.0, 1.0, 0.0]}));
    });
    expect_error(
        &gltf.write_glb(dir.path(), "flat-camera.glb"),
        "camera 0: its node's transform is singular",
    );
}

#[test]
fn non_affine_matrix_and_no_scene() {
    let dir = temp_dir("bad-matrix");
    let gltf = triangle(|g, _| {
        g.json["nodes"][0]["matrix"] =
            json!([1.0, 0.0, 0.0, 0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    });
    expect_error(&gltf.write_glb(dir.path(), "matrix.glb"), "node 0: matrix's last row");
    let gltf = triangle(|g, _| {
        let root = g.json.as_object_mut().unwrap();
        root.remove("scene");
        root.remove("scenes");
    });
    expect_error(&gltf.write_glb(dir.path(), "noscene.glb"), "no scene");
}

/// A one-triangle .gltf whose buffer lives at `uri`.
fn with_buffer_uri(dir: &Path, name: &str, uri: &str) -> std::path::PathBuf {
    let (text, _) = triangle(|_, _| {}).gltf_external(uri);
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn uris_outside_the_gltf_folder_are_refused() {
    let dir = temp_dir("bad-uri-escape");
    let inner = dir.path().join("inner");
    std::fs::create_dir_all(&inner).unwrap();
    let (_, bin) = triangle(|_, _| {}).gltf_external("x.bin");
    std::fs::write(dir.path().join("outside.bin"), &bin).unwrap();
    expect_error(&with_buffer_uri(&inner, "up.gltf", "../outside.bin"), "leaves the glTF's folder");
    expect_error(&with_buffer_uri(&inner, "abs.gltf", "/dev/zero"), "absolute path");
    let outside = dir.path().join("outside.bin").display().to_string();
    expect_error(&with_buffer_uri(&inner, "file.gltf", &format!("file://{outside}")), "absolute path");
}

#[test]
fn special_files_are_refused_without_blocking() {
    let dir = temp_dir("bad-special");
    let fifo = dir.path().join("pipe.bin");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    // Reading the FIFO would block forever; it must be refused from its metadata.
    expect_error(&with_buffer_uri(dir.path(), "fifo.gltf", "pipe.bin"), "FIFO");
    let avatar_fifo = dir.path().join("avatar.glb");
    assert!(std::process::Command::new("mkfifo").arg(&avatar_fifo).status().unwrap().success());
    expect_error(&avatar_fifo, "not a regular file");
    if Path::new("/dev/zero").exists() {
        std::os::unix::fs::symlink("/dev/zero", dir.path().join("zero.bin")).unwrap();
        expect_error(&with_buffer_uri(dir.path(), "zero.gltf", "zero.bin"), "character device");
    }
}

/// CRC-32 (IEEE) for patching PNG chunks.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

#[test]
fn a_texture_declaring_too_many_texels_is_refused_before_decoding() {
    let dir = temp_dir("bad-texture-bomb");
    let mut png = Vec::new();
    image::RgbaImage::new(1, 1)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    // IHDR starts at byte 8: length (4), "IHDR" (4), width (4), height (4), ..., CRC after 13 bytes.
    png[16..20].copy_from_slice(&11_000u32.to_be_bytes());
    png[20..24].copy_from_slice(&11_000u32.to_be_bytes());
    let crc = crc32(&png[12..29]);
    png[29..33].copy_from_slice(&crc.to_be_bytes());
    let gltf = triangle(|g, _| {
        let view = g.view(&png);
        g.push("images", json!({"bufferView": view, "mimeType": "image/png"}));
        g.push("textures", json!({"source": 0}));
        g.push("materials", json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}));
        g.json["meshes"][0]["primitives"][0]["material"] = json!(0);
    });
    expect_error(&gltf.write_glb(dir.path(), "bomb.glb"), "11000");
}

#[test]
fn too_many_instances_are_refused() {
    let dir = temp_dir("bad-instances");
    let gltf = triangle(|g, mesh| {
        for _ in 0..16_384 {
            g.root_node(json!({"mesh": mesh}));
        }
    });
    expect_error(&gltf.write_glb(dir.path(), "stacked.glb"), "more than the 16384 accepted");
}
