//! `render --sequence` on `synth` output renders the very face its landmarks came from: the
//! line's camera (size, intrinsics, pose) and identity are used, so the ray through each
//! generated landmark meets the rendered surface at that landmark's anchor.

mod bundled_support;

use std::process::Command;

use glam::{Vec2, Vec3};
use yanimoji::avatar::MorphWeights;
use yanimoji::face::record::CameraRecord;
use yanimoji::face::{FaceParams, Identity};
use yanimoji::output::png::{self, Tonemap};
use yanimoji::render::Ray;
use yanimoji::render::{Scene, Settings};
use yanimoji::{HeadPose, Weights};

fn yanimoji(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).current_dir(dir).output().unwrap()
}

#[test]
fn a_synth_line_renders_with_its_camera_and_identity() {
    let dir = tempfile::Builder::new()
        .prefix(&format!("yanimoji-seq-camera-{}-", std::process::id()))
        .tempdir()
        .unwrap();
    std::fs::create_dir_all(dir.path().join("frames")).unwrap();
    let synth = yanimoji(
        &["synth", "--preset", "smile", "--yaw", "20", "--pitch", "-8", "--roll", "4"]
            .into_iter()
            .chain(["--identity", "random", "--seed", "5", "--out", "s.jsonl"])
            .collect::<Vec<_>>(),
        dir.path(),
    );
    assert!(synth.status.success(), "{}", String::from_utf8_lossy(&synth.stderr));
    let avatar_path = bundled_support::avatar().source().display().to_string();
    let render = yanimoji(
        &["render", "--avatar", &avatar_path, "--sequence", "s.jsonl", "--spp", "1", "--out", "frames"],
        dir.path(),
    );
    assert!(render.status.success(), "{}", String::from_utf8_lossy(&render.stderr));
    let image = image::open(dir.path().join("frames/frame_00000.png")).unwrap();
    assert_eq!((image.width(), image.height()), (640, 480), "the line's camera sets the size");

    let line: serde_json::Value = serde_json::from_str(
        std::fs::read_to_string(dir.path().join("s.jsonl")).unwrap().lines().next().unwrap(),
    )
    .unwrap();
    let identity: Identity = serde_json::from_value(line["identity"].clone()).unwrap();
    assert!(!identity.is_neutral(), "a random identity");
    let pose: HeadPose = serde_json::from_value(line["pose"].clone()).unwrap();
    let weights = Weights::from_json_value(&line["truth"]).unwrap();
    let record: CameraRecord = serde_json::from_value(line["camera"].clone()).unwrap();
    let camera = record.to_camera(glam::Affine3A::IDENTITY).unwrap();
    let landmarks: Vec<Vec2> = line["landmarks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Vec2::new(p[0].as_f64().unwrap() as f32, p[1].as_f64().unwrap() as f32))
        .collect();

    // The mesh the renderer should have drawn, and the anchors the generator projected.
    let (avatar, generator) = (bundled_support::avatar(), bundled_support::generator());
    let mut mesh = avatar.morph(&MorphWeights::from(weights));
    generator.identity_warp(&identity).warp_mesh(&mut mesh);
    let mesh = mesh.transformed(&generator.pose_transform(&pose));
    let scene = Scene::build(avatar.topology(), &mesh, avatar.materials(), avatar.textures());
    let params = FaceParams { weights, pose, identity, camera: Some(camera), ..FaceParams::default() };
    let anchors = generator.posed_anchors(&params);

    // Points 17–67 (the jaw line may sit on the outline, not on its anchor) are visible here.
    let misses: Vec<(usize, f32)> = (17..68)
        .map(|i| {
            let (origin, direction) = camera.ray_through(landmarks[i]);
            let hit = scene.intersect(&Ray::new(origin, direction, 0.0, f32::INFINITY));
            let surface = hit.map_or(Vec3::splat(f32::INFINITY), |h| Vec3::from(origin + direction * h.t));
            (i, (surface - anchors[i]).length() * 1000.0)
        })
        .filter(|&(_, mm)| mm > 1.0)
        .collect();
    assert!(misses.len() <= 2, "rays through landmarks that miss their anchor by > 1 mm: {misses:?}");

    // And the command drew exactly that scene through exactly that camera.
    let settings = Settings { samples_per_pixel: 1, ..Settings::default() };
    let film = yanimoji::render::render(&scene, &camera, &settings, &|_, _| {}).unwrap();
    let expected = png::encode(&film, Tonemap::None, png::Channels::Rgb).unwrap();
    let expected = image::load_from_memory(&expected).unwrap().to_rgb8();
    assert!(expected == image.to_rgb8(), "the command's frame differs from the scene the line describes");
}
