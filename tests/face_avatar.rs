//! The generator on the bundled avatar: anatomy, the left/right convention, what each
//! blendshape moves (against the loader's observability table), pose signs, and agreement with
//! the geometry the renderer draws.

mod bundled_support;

use glam::{Vec2, Vec3};
use yanimoji::avatar::observability::{observability, ObservabilityClass};
use yanimoji::avatar::MorphWeights;
use yanimoji::face::{Contour, FaceParams, Identity, Preset};
use yanimoji::{Blendshape, HeadPose, Landmarks, Weights};

use bundled_support::{avatar, generator};

fn sample(weights: Weights, pose: HeadPose) -> Landmarks {
    generator().generate(&FaceParams { weights, pose, ..FaceParams::default() }).unwrap().landmarks
}

fn one(shape: Blendshape) -> Landmarks {
    sample(Weights::NEUTRAL.with(shape, 1.0), HeadPose::FRONTAL)
}

/// Eye aspect ratio (Soukupová & Čech 2016): lid gaps over corner distance.
fn ear(l: &Landmarks, first: usize) -> f32 {
    let p = |k: usize| l.point(first + k);
    (p(1).distance(p(5)) + p(2).distance(p(4))) / (2.0 * p(0).distance(p(3)))
}

#[test]
fn neutral_frontal_landmarks_are_anatomically_ordered() {
    let l = sample(Weights::NEUTRAL, HeadPose::FRONTAL);
    let y = |i: usize| l.point(i).y;
    let mean_y = |r: std::ops::Range<usize>| r.clone().map(y).sum::<f32>() / r.len() as f32;
    assert!(mean_y(17..27) < mean_y(36..48), "brows above eyes");
    assert!(mean_y(36..48) < y(30), "eyes above the nose tip");
    assert!(y(30) < y(51) && y(51) < y(57) && y(57) < y(8), "nose tip, mouth, chin");
    // Image-left eye 36–41 is the subject's right: left of 42–47, and each eye runs left to right.
    assert!(l.point(39).x < l.point(42).x && l.point(36).x < l.point(39).x && l.point(42).x < l.point(45).x);
    assert!(l.point(0).x < l.point(8).x && l.point(8).x < l.point(16).x && l.point(48).x < l.point(54).x);
    assert!(y(37) < y(41) && y(44) < y(46), "upper lids above lower lids");
    let width = l.point(16).x - l.point(0).x;
    assert!((150.0..=250.0).contains(&width), "a face about 200 px wide: {width}");
}

#[test]
fn eye_blink_left_closes_the_image_right_eye_only() {
    let (neutral, blink) = (sample(Weights::NEUTRAL, HeadPose::FRONTAL), one(Blendshape::EyeBlinkL));
    assert!(
        ear(&blink, 42) < 0.4 * ear(&neutral, 42),
        "42–47 close: {} → {}",
        ear(&neutral, 42),
        ear(&blink, 42)
    );
    assert!((ear(&blink, 36) - ear(&neutral, 36)).abs() < 0.1 * ear(&neutral, 36), "36–41 stay open");
    let wink = sample(Preset::WinkRight.weights(), HeadPose::FRONTAL);
    assert!(ear(&wink, 36) < 0.4 * ear(&neutral, 36) && ear(&wink, 42) > 0.8 * ear(&neutral, 42));
}

#[test]
fn mouth_smile_right_raises_corner_48() {
    let (neutral, smile) = (sample(Weights::NEUTRAL, HeadPose::FRONTAL), one(Blendshape::MouthSmileR));
    let rise = |i: usize| neutral.point(i).y - smile.point(i).y;
    assert!(rise(48) > 1.0, "48 (image-left) rises: {}", rise(48));
    assert!(rise(54).abs() < 0.3 * rise(48), "54 much less: {}", rise(54));
}

#[test]
fn yaw_moves_the_nose_tip_to_the_documented_side() {
    let front = sample(Weights::NEUTRAL, HeadPose::FRONTAL).point(30).x;
    let right = sample(Weights::NEUTRAL, HeadPose::from_degrees(20.0, 0.0, 0.0)).point(30).x;
    let left = sample(Weights::NEUTRAL, HeadPose::from_degrees(-20.0, 0.0, 0.0)).point(30).x;
    assert!(right > front + 5.0 && left < front - 5.0, "{left} {front} {right}");
}

#[test]
fn jaw_open_increases_the_inner_lip_gap() {
    let gap = |w: f32| {
        let l = sample(Weights::NEUTRAL.with(Blendshape::JawOpen, w), HeadPose::FRONTAL);
        l.point(66).y - l.point(62).y
    };
    assert!(gap(0.5) > gap(0.0) + 2.0 && gap(1.0) > gap(0.5) + 2.0, "{} {} {}", gap(0.0), gap(0.5), gap(1.0));
}

#[test]
fn each_blendshape_moves_the_landmarks_its_observability_row_says() {
    let table = observability(avatar()).expect("the avatar has anchors");
    let neutral = sample(Weights::NEUTRAL, HeadPose::FRONTAL);
    let iod_px = neutral.interocular_distance();
    let model = generator().model();
    for row in table.rows.iter().filter(|r| r.blendshape.is_some()) {
        let shape = row.blendshape.unwrap();
        let moved = one(shape);
        let max_px = (0..68).map(|i| moved.point(i).distance(neutral.point(i))).fold(0.0, f32::max);
        let max_iod_2d = max_px / iod_px;
        // A projection never lengthens a displacement by more than the perspective ratio of
        // depths (a few percent at 45 cm); toward-camera motion (JawFwd) may vanish.
        assert!(max_iod_2d <= 1.15 * row.max_iod + 1e-3, "{shape}: 2D {max_iod_2d} > 3D {}", row.max_iod);
        // A strong row whose motion is mostly in the image plane is visible in 2D.
        let deltas = model.anchors(&Weights::NEUTRAL.with(shape, 1.0));
        let in_plane = (0..68)
            .map(|i| deltas[i] - model.neutral_anchors()[i])
            .map(|d| (Vec2::new(d.x, d.y).length(), d.z.abs()))
            .fold((0.0f32, 0.0f32), |(a, b), (p, z)| (a.max(p), b.max(z)));
        if row.class == ObservabilityClass::Strong && in_plane.0 > in_plane.1 {
            assert!(max_iod_2d >= 0.5 * row.max_iod, "{shape}: strong row but 2D {max_iod_2d}");
        }
        if row.class == ObservabilityClass::Unobservable {
            assert!(max_iod_2d < 0.01, "{shape}: unobservable row but 2D {max_iod_2d}");
        }
    }
    // The cues of docs/faces.md §3 for the strong shapes.
    let y = |l: &Landmarks, i: usize| l.point(i).y;
    assert!(y(&one(Blendshape::BrowsUC), 21) < y(&neutral, 21) - 1.0, "inner brow rises");
    assert!(y(&one(Blendshape::BrowsUL), 26) < y(&neutral, 26) - 1.0, "subject's left outer brow (26) rises");
    assert!(y(&one(Blendshape::EyeOpenR), 37) < y(&neutral, 37) - 0.3, "subject's right upper lid (37) up");
    let jaw = one(Blendshape::JawOpen);
    assert!(jaw.point(8).distance(jaw.point(33)) > neutral.point(8).distance(neutral.point(33)) + 3.0);
    let mouth_x = |l: &Landmarks| (l.point(48).x + l.point(54).x) / 2.0 - l.point(30).x;
    assert!(
        mouth_x(&one(Blendshape::MouthLeft)) > mouth_x(&neutral) + 1.0,
        "to the subject's left = image-right"
    );
    assert!(mouth_x(&one(Blendshape::MouthRight)) < mouth_x(&neutral) - 1.0);
}

#[test]
fn the_basis_reproduces_morph_anchors() {
    let model = generator().model();
    for (k, preset) in Preset::ALL.iter().enumerate() {
        let w = preset.weights().with(Blendshape::ALL[k * 4], 0.3);
        let exact = avatar().morph_anchors(&MorphWeights::from(w)).unwrap();
        let basis = model.anchors(&w);
        for i in 0..68 {
            assert!(exact[i].distance(basis[i]) < 1e-5, "{preset} point {i}");
        }
    }
}

#[test]
fn landmarks_lie_on_the_mesh_the_renderer_draws() {
    // The renderer's path: morph the whole mesh, warp it, pose it; the anchors' triangles of
    // that mesh, projected with the same Camera, are the landmarks.
    let g = generator();
    let params = FaceParams {
        weights: Preset::Surprise.weights(),
        pose: HeadPose::from_degrees(18.0, -6.0, 4.0),
        identity: Identity::random(3, 0),
        ..FaceParams::default()
    };
    let s = g.generate(&params).unwrap();
    let mut mesh = avatar().morph(&MorphWeights::from(params.weights));
    g.identity_warp(&params.identity).warp_mesh(&mut mesh);
    let posed = mesh.transformed(&g.pose_transform(&params.pose));
    let triangles = &avatar().topology().triangles;
    for (i, anchor) in avatar().landmark_anchors().unwrap().iter().enumerate() {
        let t = triangles[anchor.triangle as usize];
        let b = anchor.barycentric;
        let p: Vec3 = (0..3).map(|k| posed.positions[t[k] as usize] * b[k]).sum();
        let q = s.camera.project(p).unwrap();
        // The warp is smooth over a triangle (mm) so interpolating warped corners differs from
        // warping the interpolated point by far less than a pixel.
        assert!(q.distance(s.landmarks.point(i)) < 0.05, "point {i}: {q} vs {}", s.landmarks.point(i));
    }
}

#[test]
fn silhouette_jaw_points_follow_the_outline_when_turned() {
    let g = generator();
    for yaw in [-30.0f32, 30.0] {
        let at = |contour| {
            let p =
                FaceParams { pose: HeadPose::from_degrees(yaw, 0.0, 0.0), contour, ..FaceParams::default() };
            g.generate(&p).unwrap().landmarks
        };
        let (anchored, silhouette) = (at(Contour::Anchored), at(Contour::Silhouette));
        // yaw > 0 turns the image-right jaw (9–16) away: its anchors hide behind the cheek and
        // the outline lies further image-right of them (mirrored for yaw < 0).
        let side = yaw.signum();
        let far: Vec<usize> = if yaw > 0.0 { (9..17).collect() } else { (0..8).collect() };
        let mut total_shift = 0.0;
        for &j in &far {
            assert!(g.model().silhouette_candidates(j) > 0, "jaw {j} has candidates");
            let shift = side * (silhouette.point(j).x - anchored.point(j).x);
            let limit = yanimoji::face::contour::MARGIN_PX + 0.5;
            assert!(shift > -limit, "yaw {yaw} jaw {j}: the outline moved towards the hidden side ({shift})");
            total_shift += shift;
        }
        assert!(total_shift / far.len() as f32 > 2.0, "yaw {yaw}: far-side points slide out to the outline");
        for i in 17..68 {
            assert_eq!(silhouette.point(i), anchored.point(i));
        }
    }
}

#[test]
fn the_renderer_sees_each_inner_landmark_on_the_front_surface() {
    use yanimoji::render::{Ray, Scene};
    let g = generator();
    let params = FaceParams { pose: HeadPose::from_degrees(10.0, -5.0, 0.0), ..FaceParams::default() };
    let sample = g.generate(&params).unwrap();
    let posed =
        avatar().morph(&MorphWeights::from(params.weights)).transformed(&g.pose_transform(&params.pose));
    let scene = Scene::build(avatar().topology(), &posed, avatar().materials(), avatar().textures());
    let anchors = g.posed_anchors(&params);
    // Brows, nose, eyes and lips are in plain view at a small yaw: the first surface along each
    // landmark's ray is the landmark itself, not something in front of it.
    let hidden: Vec<usize> = (17..68)
        .filter(|&i| {
            let (origin, direction) = sample.camera.ray_through(sample.landmarks.point(i));
            let hit = scene.intersect(&Ray::new(origin, direction, 0.0, f32::INFINITY));
            let d = hit.map_or(f32::INFINITY, |h| Vec3::from(origin + direction * h.t).distance(anchors[i]));
            // 1 mm: brow strips and lids stand a little proud of the skin their anchors sit on.
            d > 1e-3
        })
        .collect();
    assert!(hidden.is_empty(), "landmarks behind another surface: {hidden:?}");
}
