//! `FaceModel::from_avatar` and `yanimoji synth` on the synthetic head written as a real `.glb`:
//! the loader's morphing and the generator's own basis agree, and the command writes what it says.

mod face_support;

use std::process::Command;

use glam::Vec3;
use yanimoji::avatar::MorphWeights;
use yanimoji::face::{Contour, FaceModel, FaceParams, Generator, Identity, MeshBasis};
use yanimoji::{Blendshape, HeadPose, Weights};

use face_support::glb;

/// The head written to `head.glb` in a scratch folder, and that folder's guard: the folder is
/// removed with everything in it when the guard is dropped, so keep it while the file is used.
fn written(tag: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::Builder::new()
        .prefix(&format!("yanimoji-face-glb-{tag}-{}-", std::process::id()))
        .tempdir()
        .unwrap();
    let path = dir.path().join("head.glb");
    glb::write(&path);
    (dir, path)
}

#[test]
fn from_avatar_matches_the_model_built_from_its_parts() {
    let (_dir, path) = written("model");
    let avatar = yanimoji::avatar::load(&path).unwrap();
    let from_file = Generator::from_avatar(&avatar).unwrap();
    // The same head by hand: anchors at the chosen vertices, deltas from the same fields.
    let mesh = face_support::mesh(glb::RINGS, glb::SEGMENTS);
    let anchors = glb::anchor_points(&mesh);
    let mut deltas = Box::new([[Vec3::ZERO; 68]; Blendshape::COUNT]);
    for s in face_support::SHAPES {
        // The file's anchors move with their triangle's vertices.
        let mut moved = mesh.clone();
        for p in &mut moved.positions {
            *p += face_support::field(s, *p);
        }
        let moved = glb::anchor_points(&moved);
        deltas[s.index()] = std::array::from_fn(|i| moved[i] - anchors[i]);
    }
    let basis = MeshBasis {
        deltas: face_support::SHAPES
            .iter()
            .map(|&s| {
                let dp = mesh.positions.iter().map(|&p| face_support::field(s, p)).collect();
                (s, dp, vec![Vec3::ZERO; mesh.positions.len()])
            })
            .collect(),
        neutral: mesh,
        triangles: glb::triangles(),
    };
    let by_hand = Generator::new(FaceModel::from_parts(anchors, deltas, Some(glb::pivot()), &basis).unwrap());
    let w = Weights::NEUTRAL.with(Blendshape::JawOpen, 0.6).with(Blendshape::MouthSmileR, 1.0);
    assert_eq!(avatar.morph_anchors(&MorphWeights::from(w)).map(|a| a.len()), Some(68));
    for contour in [Contour::Anchored, Contour::Silhouette] {
        let p = FaceParams {
            weights: w,
            pose: HeadPose::from_degrees(25.0, 8.0, -4.0),
            identity: Identity::random(2, 0),
            contour,
            ..FaceParams::default()
        };
        let (a, b) = (from_file.generate(&p).unwrap(), by_hand.generate(&p).unwrap());
        for i in 0..68 {
            let d = a.landmarks.point(i).distance(b.landmarks.point(i));
            assert!(d < 1e-2, "{contour:?} point {i}: {d} px");
        }
    }
}

#[test]
fn synth_writes_jsonl_pts_and_plots_deterministically() {
    let (_dir, path) = written("cli");
    let dir = path.parent().unwrap();
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_yanimoji"))
            .arg("synth")
            .args(["--avatar", path.to_str().unwrap()])
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        out.stdout
    };
    let args = ["--frames", "40", "--fps", "25", "--seed", "3", "--noise-px", "0.7", "--identity", "random"];
    let (a, b) = (run(&args), run(&args));
    assert_eq!(a, b, "same seed, same bytes");
    let text = String::from_utf8(a).unwrap();
    assert_eq!(text.lines().count(), 40);
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(first["frame"], 0);
    assert_eq!(first["landmarks"].as_array().unwrap().len(), 68);
    assert_eq!(first["truth"]["JawOpen"], 0.0);
    assert_eq!(first["pose"]["yaw"], 0.0, "lead-in is frontal");
    let out = dir.join("one.pts");
    let plot = dir.join("one.png");
    let stdout = run(&[
        "--weights",
        "JawOpen=1",
        "--yaw",
        "-15",
        "--format",
        "pts",
        "--out",
        out.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(stdout.is_empty());
    let l = yanimoji::landmarks::read_file(&out).unwrap();
    assert!(l.point(66).y > l.point(62).y);
    assert!(std::fs::read(&plot).unwrap().starts_with(b"\x89PNG"));
    let fr = run(&["--format", "face_recognition", "--contour", "silhouette"]);
    let v: serde_json::Value = serde_json::from_slice(&fr).unwrap();
    assert_eq!(v["chin"].as_array().unwrap().len(), 17);
}

#[test]
fn the_renderer_sees_each_landmark_where_the_generator_put_it() {
    use yanimoji::render::{Ray, Scene};
    let (_dir, path) = written("render");
    let avatar = yanimoji::avatar::load(&path).unwrap();
    let g = Generator::from_avatar(&avatar).unwrap();
    let params = FaceParams {
        weights: Weights::NEUTRAL.with(Blendshape::JawOpen, 0.5),
        pose: HeadPose::from_degrees(15.0, -5.0, 3.0),
        identity: Identity::random(5, 0),
        ..FaceParams::default()
    };
    let sample = g.generate(&params).unwrap();
    // The renderer's geometry: morph, warp, pose; its BVH; rays from the sample's own camera.
    let mut mesh = avatar.morph(&MorphWeights::from(params.weights));
    g.identity_warp(&params.identity).warp_mesh(&mut mesh);
    let posed = mesh.transformed(&g.pose_transform(&params.pose));
    let scene = Scene::build(avatar.topology(), &posed, avatar.materials(), avatar.textures());
    let anchors = g.posed_anchors(&params);
    for (i, anchor) in anchors.iter().enumerate().skip(17) {
        let (origin, direction) = sample.camera.ray_through(sample.landmarks.point(i));
        let hit =
            scene.intersect(&Ray::new(origin, direction, 0.0, f32::INFINITY)).expect("the ray hits the head");
        let seen = Vec3::from(origin + direction * hit.t);
        // The first surface along the landmark's ray is the landmark's own point (0.2 mm: the
        // warp bends triangles by less than that).
        assert!(seen.distance(*anchor) < 2e-4, "point {i}: {} mm off", 1e3 * seen.distance(*anchor));
    }
}
