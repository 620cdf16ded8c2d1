//! Loading and morphing hand-built glTF fixtures, checked against positions worked out by hand.

mod avatar_support;

use avatar_support::{grid_face, temp_dir, GltfBuilder, U16, U32, U8};
use glam::{Vec3, Vec4};
use serde_json::json;
use yanimoji::avatar::{self, MorphWeights};
use yanimoji::{Blendshape, Weights};

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

fn assert_positions(actual: &[Vec3], expected: &[[f32; 3]]) {
    assert_eq!(actual.len(), expected.len());
    for (i, (a, e)) in actual.iter().zip(expected).enumerate() {
        assert!(close(*a, Vec3::from(*e)), "vertex {i}: {a} != {e:?}");
    }
}

const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// One triangle mesh with the given targets and mesh extras, placed by `node`.
fn triangle_mesh(
    gltf: &mut GltfBuilder,
    targets: Vec<serde_json::Value>,
    extras: serde_json::Value,
) -> usize {
    let position = gltf.vec3s(&TRIANGLE);
    gltf.push(
        "meshes",
        json!({"primitives": [{"attributes": {"POSITION": position}, "targets": targets}], "extras": extras}),
    )
}

#[test]
fn sparse_targets_with_and_without_a_base_view() {
    let dir = temp_dir("sparse");
    let mut gltf = GltfBuilder::new();
    // Target 0: sparse over zeros (no bufferView): vertex 2 += (0, 0, 2).
    let t0 = gltf.sparse_vec3s(3, None, &[2], &[[0.0, 0.0, 2.0]]);
    // Target 1: a base of (1, 0, 0) everywhere, with vertex 0 replaced by (0, 4, 0).
    let t1 = gltf.sparse_vec3s(3, Some(&[[1.0, 0.0, 0.0]; 3]), &[0], &[[0.0, 4.0, 0.0]]);
    let mesh = triangle_mesh(&mut gltf, vec![json!({"POSITION": t0}), json!({"POSITION": t1})], json!(null));
    gltf.root_node(json!({"mesh": mesh}));
    let avatar = avatar::load(&gltf.write_glb(dir.path(), "sparse.glb")).unwrap();
    let weights = MorphWeights { by_index: vec![(0, 0.5), (1, 0.25)], ..Default::default() };
    // p = p0 + 0.5 Δ0 + 0.25 Δ1.
    assert_positions(
        &avatar.morph(&weights).positions,
        &[[0.0, 1.0, 0.0], [1.25, 0.0, 0.0], [0.25, 1.0, 1.0]],
    );
}

#[test]
fn u8_u16_u32_and_absent_indices_give_the_same_triangles() {
    let dir = temp_dir("indices");
    let quad = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    let mut triangles = Vec::new();
    for component in [U8, U16, U32] {
        let mut gltf = GltfBuilder::new();
        let position = gltf.vec3s(&quad);
        let indices = gltf.indices(&[0, 1, 2, 0, 2, 3], component);
        let mesh = gltf.push(
            "meshes",
            json!({"primitives": [{"attributes": {"POSITION": position}, "indices": indices}]}),
        );
        gltf.root_node(json!({"mesh": mesh}));
        let avatar = avatar::load(&gltf.write_glb(dir.path(), &format!("indices{component}.glb"))).unwrap();
        triangles.push(avatar.topology().triangles.clone());
    }
    assert_eq!(triangles[0], vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(triangles[0], triangles[1]);
    assert_eq!(triangles[0], triangles[2]);

    let mut gltf = GltfBuilder::new();
    let position = gltf.vec3s(&TRIANGLE);
    let mesh = gltf.push("meshes", json!({"primitives": [{"attributes": {"POSITION": position}}]}));
    gltf.root_node(json!({"mesh": mesh}));
    let avatar = avatar::load(&gltf.write_glb(dir.path(), "none.glb")).unwrap();
    assert_eq!(avatar.topology().triangles, vec![[0, 1, 2]]);
}

#[test]
fn strips_and_fans_follow_the_spec_formulas() {
    let dir = temp_dir("strips");
    let five: Vec<[f32; 3]> = (0..5).map(|i| [i as f32, (i % 2) as f32, 0.0]).collect();
    let mut gltf = GltfBuilder::new();
    let position = gltf.vec3s(&five);
    let strip =
        gltf.push("meshes", json!({"primitives": [{"attributes": {"POSITION": position}, "mode": 5}]}));
    let fan = gltf.push("meshes", json!({"primitives": [{"attributes": {"POSITION": position}, "mode": 6}]}));
    gltf.root_node(json!({"mesh": strip}));
    gltf.root_node(json!({"mesh": fan}));
    let avatar = avatar::load(&gltf.write_glb(dir.path(), "strips.glb")).unwrap();
    // Strip (glTF §3.7.2.1): {v_i, v_(i+1+i%2), v_(i+2-i%2)}; fan: {v_(i+1), v_(i+2), v_0}; the
    // fan's vertices are offset by the strip's five.
    assert_eq!(
        avatar.topology().triangles,
        vec![[0, 1, 2], [1, 3, 2], [2, 3, 4], [6, 7, 5], [7, 8, 5], [8, 9, 5]]
    );
}

#[test]
fn nested_trs_and_matrix_nodes_place_morphed_vertices() {
    let dir = temp_dir("nodes");
    let mut gltf = GltfBuilder::new();
    let delta = gltf.vec3s(&[[0.0, 1.0, 0.0]; 3]);
    let mesh =
        triangle_mesh(&mut gltf, vec![json!({"POSITION": delta})], json!({"targetNames": ["JawOpen"]}));
    let child = gltf.push("nodes", json!({"mesh": mesh, "translation": [1.0, 0.0, 0.0]}));
    let half = std::f32::consts::FRAC_1_SQRT_2;
    gltf.root_node(json!({
        "children": [child], "translation": [1.0, 2.0, 3.0],
        "rotation": [0.0, 0.0, half, half], "scale": [2.0, 2.0, 2.0]
    }));
    // Column-major: scale 3, translation (10, 0, 0).
    gltf.root_node(json!({"mesh": mesh, "matrix": [3.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 10.0, 0.0, 0.0, 1.0]}));
    let avatar = avatar::load(&gltf.write_glb(dir.path(), "nodes.glb")).unwrap();
    let posed = avatar.morph(&Weights::NEUTRAL.with(Blendshape::JawOpen, 1.0).into());
    // Child: p + (0,1,0) + (1,0,0); parent: ×2, then Rz(90°) (x, y) → (−y, x), then + (1, 2, 3).
    // (0,0,0) → (1,1,0) → (2,2,0) → (−2,2,0) → (−1,4,3); (1,0,0) → (2,1,0) → (4,2,0) → (−2,4,0) → (−1,6,3);
    // (0,1,0) → (1,2,0) → (2,4,0) → (−4,2,0) → (−3,4,3). Matrix node: 3 (p + (0,1,0)) + (10,0,0).
    assert_positions(
        &posed.positions,
        &[
            [-1.0, 4.0, 3.0],
            [-1.0, 6.0, 3.0],
            [-3.0, 4.0, 3.0],
            [10.0, 3.0, 0.0],
            [13.0, 3.0, 0.0],
            [10.0, 6.0, 0.0],
        ],
    );
    assert_eq!(avatar.mesh_instances().len(), 2);
    assert_eq!(avatar.morph_targets().len(), 1, "one mesh, one target slot, however often it is placed");
}

#[test]
fn normals_use_the_inverse_transpose_and_mirrors_keep_ccw_winding() {
    let dir = temp_dir("normals");
    let mut gltf = GltfBuilder::new();
    let position = gltf.vec3s(&TRIANGLE);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let normal = gltf.vec3s(&[[s, s, 0.0]; 3]);
    let mesh = gltf
        .push("meshes", json!({"primitives": [{"attributes": {"POSITION": position, "NORMAL": normal}}]}));
    gltf.root_node(json!({"mesh": mesh, "scale": [1.0, 2.0, 1.0]}));
    gltf.root_node(json!({"mesh": mesh, "scale": [-1.0, 1.0, 1.0]}));
    let avatar = avatar::load(&gltf.write_glb(dir.path(), "normals.glb")).unwrap();
    let posed = avatar.morph(&MorphWeights::default());
    // diag(1, 2, 1)⁻ᵀ = diag(1, ½, 1): (1, 1, 0) → (1, ½, 0) ∝ (2, 1, 0)/√5.
    assert!(close(posed.normals[0], Vec3::new(2.0, 1.0, 0.0) / 5f32.sqrt()), "{}", posed.normals[0]);
    // The mirror: (1, 1, 0) → (−1, 1, 0)/√2, and the triangle's last two vertices swap.
    assert!(close(posed.normals[3], Vec3::new(-s, s, 0.0)), "{}", posed.normals[3]);
    assert_eq!(avatar.topology().triangles, vec![[0, 1, 2], [3, 5, 4]]);
}

#[test]
fn missing_normals_are_smooth_and_area_weighted() {
    let dir = temp_dir("computed");
    let mut gltf = GltfBuilder::new();
    let position = gltf.vec3s(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -2.0]]);
    let indices = gltf.indices(&[0, 1, 2, 0, 3, 1], U16);
    let mesh = gltf
        .push("meshes", json!({"primitives": [{"attributes": {"POSITION": position}, "indices": indices}]}));
    gltf.root_node(json!({"mesh": mesh}));
    let avatar = avatar::load(&gltf.write_glb(dir.path(), "computed.glb")).unwrap();
    let n = avatar.morph(&MorphWeights::default()).normals;
    // Triangle A (0,1,2): cross (1,0,0)×(0,1,0) = (0,0,1). Triangle B (0,3,1): (0,0,−2)×(1,0,0) = (0,−2,0),
    // twice A's area. Shared vertices 0 and 1: (0,−2,1)/√5.
    let shared = Vec3::new(0.0, -2.0, 1.0) / 5f32.sqrt();
    assert!(close(n[0], shared) && close(n[1], shared), "{n:?}");
    assert!(close(n[2], Vec3::Z) && close(n[3], Vec3::NEG_Y), "{n:?}");
}

#[test]
fn two_primitives_share_a_target_driven_by_an_arkit_name() {
    let dir = temp_dir("shared");
    let mut gltf = GltfBuilder::new();
    let a = gltf.vec3s(&TRIANGLE);
    let b = gltf.vec3s(&[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]);
    let da = gltf.vec3s(&[[0.0, -1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
    let db = gltf.vec3s(&[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 3.0]]);
    let mesh = gltf.push(
        "meshes",
        json!({"primitives": [
            {"attributes": {"POSITION": a}, "targets": [{"POSITION": da}]},
            {"attributes": {"POSITION": b}, "targets": [{"POSITION": db}]}],
            "extras": {"targetNames": ["jawOpen"]}}),
    );
    gltf.root_node(json!({"mesh": mesh}));
    let avatar = avatar::load(&gltf.write_glb(dir.path(), "shared.glb")).unwrap();
    assert_eq!(avatar.morph_targets()[0].blendshape, Some(Blendshape::JawOpen));
    let posed = avatar.morph(&Weights::NEUTRAL.with(Blendshape::JawOpen, 0.5).into());
    assert_positions(
        &posed.positions,
        &[
            [0.0, -0.5, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [0.0, 1.0, 2.5],
        ],
    );
}

#[test]
fn node_weights_override_mesh_weights_and_explicit_weights_override_both() {
    let dir = temp_dir("weights");
    let mut gltf = GltfBuilder::new();
    let d0 = gltf.vec3s(&[[1.0, 0.0, 0.0]; 3]);
    let d1 = gltf.vec3s(&[[0.0, 0.0, 1.0]; 3]);
    let position = gltf.vec3s(&TRIANGLE);
    let mesh = gltf.push(
        "meshes",
        json!({"primitives": [{"attributes": {"POSITION": position}, "targets": [{"POSITION": d0}, {"POSITION": d1}]}],
               "weights": [1.0, 1.0], "extras": {"targetNames": ["custom_a", "MouthSmile_L"]}}),
    );
    gltf.root_node(json!({"mesh": mesh, "weights": [0.25, 0.75]}));
    let avatar = avatar::load(&gltf.write_glb(dir.path(), "weights.glb")).unwrap();
    // Target 0 is unmapped: the node's 0.25 applies. Target 1 maps to MouthSmile_L: Weights drive it (0).
    let posed = avatar.morph(&MorphWeights::default());
    assert!(close(posed.positions[0], Vec3::new(0.25, 0.0, 0.0)), "{}", posed.positions[0]);
    let posed = avatar.morph(&Weights::NEUTRAL.with(Blendshape::MouthSmileL, 0.5).into());
    assert!(close(posed.positions[1], Vec3::new(1.25, 0.0, 0.5)), "{}", posed.positions[1]);
    let explicit = MorphWeights { by_index: vec![(0, 2.0), (1, 1.0)], ..Default::default() };
    assert!(close(avatar.morph(&explicit).positions[2], Vec3::new(2.0, 1.0, 1.0)));
}

#[test]
fn glb_embedded_and_external_buffers_load_alike() {
    let dir = temp_dir("containers");
    let gltf = grid_face(4, 3);
    let glb = gltf.write_glb(dir.path(), "face.glb");
    let embedded = dir.path().join("embedded.gltf");
    std::fs::write(&embedded, gltf.gltf_embedded()).unwrap();
    let (text, bin) = gltf.gltf_external("face%20data.bin");
    std::fs::create_dir_all(dir.path().join("ext")).unwrap();
    let external = dir.path().join("ext/external.gltf");
    std::fs::write(&external, text).unwrap();
    std::fs::write(dir.path().join("ext/face data.bin"), bin).unwrap();
    let weights: MorphWeights = Weights::NEUTRAL.with(Blendshape::EyeBlinkR, 0.5).into();
    let reference = avatar::load(&glb).unwrap();
    for path in [embedded, external] {
        let other = avatar::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(other.morph(&weights), reference.morph(&weights), "{}", path.display());
        assert_eq!(other.topology(), reference.topology());
    }
    // 4 × 4 grid, 25 vertices, bands of 25/3 = 8: target 1 (EyeBlink_R) moves vertices 8..24 by
    // 0.02 in z. Vertex v is at (i/4 − ½, j/4 − ½) with i = v % 5, j = v / 5.
    let posed = reference.morph(&weights);
    assert!(close(posed.positions[12], Vec3::new(0.0, 0.0, 0.01)), "{}", posed.positions[12]);
    assert!(close(posed.positions[8], Vec3::new(0.25, -0.25, 0.01)), "{}", posed.positions[8]);
    assert!(close(posed.positions[7], Vec3::new(0.0, -0.25, 0.0)), "{}", posed.positions[7]);
}

#[test]
fn landmark_anchors_follow_the_morphed_surface() {
    let dir = temp_dir("anchors");
    let avatar = avatar::load(&grid_face(10, 5).write_glb(dir.path(), "face.glb")).unwrap();
    let anchors = avatar.landmark_anchors().expect("anchors");
    let weights = MorphWeights {
        blendshapes: Weights::NEUTRAL.with(Blendshape::EyeBlinkL, 0.7).with(Blendshape::EyeSquintR, -0.3),
        by_index: vec![(2, 0.4)],
    };
    let posed = avatar.morph(&weights);
    let fast = avatar.morph_anchors(&weights).unwrap();
    for (j, (anchor, p)) in anchors.iter().zip(fast).enumerate() {
        let [a, b, c] =
            avatar.topology().triangles[anchor.triangle as usize].map(|v| posed.positions[v as usize]);
        let slow = anchor.barycentric.x * a + anchor.barycentric.y * b + anchor.barycentric.z * c;
        assert!(close(slow, p), "anchor {j}: {p} != {slow}");
    }
    assert_eq!(avatar.head_pivot(), Some(Vec3::new(0.0, -0.5, -0.1)));
    // morph_into reuses a buffer and agrees with morph.
    let mut reused = avatar.morph(&MorphWeights::default());
    avatar.morph_into(&weights, &mut reused);
    assert_eq!(reused, posed);
    for n in &posed.normals {
        assert!((n.length() - 1.0).abs() < 1e-5);
    }
}

#[test]
fn colours_uvs_materials_textures_and_cameras() {
    let dir = temp_dir("materials");
    let mut gltf = GltfBuilder::new();
    let position = gltf.vec3s(&TRIANGLE);
    let uv = gltf.floats(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0], "VEC2");
    let color_view = gltf.view(&[255, 0, 51, 0, 0, 0, 255, 255, 255, 0, 0, 0]);
    let color = gltf.push(
        "accessors",
        json!({"bufferView": color_view, "byteOffset": 0, "componentType": U8, "normalized": true, "count": 3, "type": "VEC3"}),
    );
    gltf.json["bufferViews"][color_view]["byteStride"] = json!(4);
    let mut png = Vec::new();
    image::RgbaImage::from_raw(2, 1, vec![0, 255, 188, 255, 255, 255, 255, 128])
        .unwrap()
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let image_view = gltf.view(&png);
    gltf.push("images", json!({"bufferView": image_view, "mimeType": "image/png"}));
    gltf.push("textures", json!({"source": 0}));
    gltf.push(
        "materials",
        json!({"name": "skin", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1.0, 1.0],
               "baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 0.5}}),
    );
    let mesh = gltf.push(
        "meshes",
        json!({"primitives": [
            {"attributes": {"POSITION": position, "TEXCOORD_0": uv, "COLOR_0": color}, "material": 0},
            {"attributes": {"POSITION": position}}]}),
    );
    gltf.root_node(json!({"mesh": mesh}));
    gltf.push("cameras", json!({"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.01}}));
    gltf.root_node(json!({"camera": 0, "name": "front", "translation": [0.0, 0.0, 2.0]}));
    let avatar = avatar::load(&gltf.write_glb(dir.path(), "materials.glb")).unwrap();
    let topology = avatar.topology();
    assert_eq!(topology.triangle_materials, vec![0, 1], "the default material is appended for primitive 1");
    assert_eq!(avatar.materials()[1], yanimoji::avatar::Material::default());
    let skin = &avatar.materials()[0];
    assert_eq!((skin.name.as_str(), skin.metallic, skin.roughness), ("skin", 0.0, 0.5));
    assert_eq!(skin.base_color_factor, Vec4::new(0.5, 0.25, 1.0, 1.0));
    assert_eq!(topology.colors[0], Vec4::new(1.0, 0.0, 0.2, 1.0));
    assert_eq!(topology.colors[3], Vec4::ONE, "no COLOR_0: white");
    assert_eq!(topology.uvs[1].to_array(), [1.0, 0.0]);
    let texture = &avatar.textures()[skin.base_color_texture.unwrap()];
    assert_eq!((texture.width, texture.height), (2, 1));
    // sRGB 188/255 = 0.7373 → ((0.7373 + 0.055) / 1.055)^2.4 = 0.5029; alpha stays linear.
    let t = texture.texels[0];
    assert!(t.x == 0.0 && t.y == 1.0 && (t.z - 0.5029).abs() < 1e-3 && t.w == 1.0, "{t}");
    assert!((texture.texels[1].w - 128.0 / 255.0).abs() < 1e-6);
    let camera = &avatar.cameras()[0];
    assert_eq!(camera.name, "front");
    assert!((camera.vertical_fov_deg - 0.5f32.to_degrees()).abs() < 1e-4);
    assert_eq!(camera.world_from_camera.translation.to_array(), [0.0, 0.0, 2.0]);
}

#[test]
fn cameras_under_scaled_nodes_get_rigid_poses() {
    // A camera node under a parent scaled by 100 (as in Khronos samples), itself scaled unevenly
    // and turned 90° about Y: the pose keeps its position and viewing axis, loses the scale.
    let dir = temp_dir("scaled-camera");
    let mut gltf = GltfBuilder::new();
    let position = gltf.vec3s(&TRIANGLE);
    let mesh = gltf.push("meshes", json!({"primitives": [{"attributes": {"POSITION": position}}]}));
    gltf.root_node(json!({"mesh": mesh}));
    gltf.push("cameras", json!({"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.01}}));
    let half = std::f32::consts::FRAC_1_SQRT_2;
    let camera_node = gltf.push(
        "nodes",
        json!({"camera": 0, "translation": [0.02, 0.0, 0.0], "rotation": [0.0, half, 0.0, half], "scale": [1.0, 3.0, 0.5]}),
    );
    gltf.root_node(json!({"children": [camera_node], "scale": [100.0, 100.0, 100.0]}));
    let avatar = avatar::load(&gltf.write_glb(dir.path(), "scaled-camera.glb")).unwrap();
    let pose = avatar.cameras()[0].world_from_camera;
    let (scale, _, translation) = pose.to_scale_rotation_translation();
    assert!((scale - Vec3::ONE).abs().max_element() < 1e-5, "scale {scale}");
    assert!((translation - Vec3::new(2.0, 0.0, 0.0)).length() < 1e-4, "position {translation}");
    // Turned 90° about Y, the camera's local −Z looks along world −X.
    let forward = pose.transform_vector3(-Vec3::Z);
    assert!((forward - Vec3::NEG_X).length() < 1e-5, "forward {forward}");
    assert!((pose.transform_vector3(Vec3::Y) - Vec3::Y).length() < 1e-5);
}
