//! The generator's pipeline on a synthetic ellipsoid head: image conventions, pose signs, the
//! default camera, the shared camera, determinism, noise statistics, identity and the silhouette
//! contour.

mod face_support;

use glam::{Vec2, Vec3};
use yanimoji::face::{contour, noise, Contour, FaceParams, Identity, Noise};
use yanimoji::{Blendshape, HeadPose, Weights};

/// A mesh vertex on the occluding contour: its normal within about 11° of perpendicular to the ray.
const ON_CONTOUR_COS: f32 = 0.2;

fn params() -> FaceParams {
    FaceParams::default()
}

#[test]
fn neutral_frontal_points_are_in_image_conventions() {
    let g = face_support::generator();
    let s = g.generate(&params()).unwrap();
    let p = |i: usize| s.landmarks.point(i);
    // y down: brows above eyes above nose tip above mouth above chin.
    assert!(p(19).y < p(37).y && p(37).y < p(30).y && p(30).y < p(51).y && p(51).y < p(8).y);
    // The subject's right (−X) is image-left: eye 36–41 left of eye 42–47, jaw 0 left of 16.
    assert!(p(39).x < p(42).x && p(0).x < p(16).x && p(48).x < p(54).x);
    // Default camera: the neutral jaw line 0–16 is 200 px wide and the face is in the image.
    assert!((p(16).x - p(0).x - 200.0).abs() < 0.5, "{}", p(16).x - p(0).x);
    assert!(s.landmarks.points().iter().all(|q| (0.0..640.0).contains(&q.x) && (0.0..480.0).contains(&q.y)));
}

#[test]
fn pose_signs_follow_the_readme() {
    let g = face_support::generator();
    let at = |pose: HeadPose| g.generate(&FaceParams { pose, ..params() }).unwrap().landmarks;
    let front = at(HeadPose::FRONTAL);
    let tip = |l: &yanimoji::Landmarks| l.point(30);
    assert!(
        tip(&at(HeadPose::from_degrees(20.0, 0.0, 0.0))).x > tip(&front).x + 10.0,
        "yaw > 0: image-right"
    );
    assert!(
        tip(&at(HeadPose::from_degrees(-20.0, 0.0, 0.0))).x < tip(&front).x - 10.0,
        "yaw < 0: image-left"
    );
    assert!(tip(&at(HeadPose::from_degrees(0.0, 20.0, 0.0))).y > tip(&front).y + 5.0, "pitch > 0: down");
    // Roll > 0 is counter-clockwise in the image: the image-right eye rises (smaller y).
    let rolled = at(HeadPose::from_degrees(0.0, 0.0, 15.0));
    assert!(rolled.point(45).y < rolled.point(36).y - 10.0);
}

#[test]
fn landmarks_are_the_shared_camera_projection_of_the_posed_anchors() {
    let g = face_support::generator();
    let p = FaceParams {
        weights: Weights::NEUTRAL.with(Blendshape::JawOpen, 0.7),
        pose: HeadPose {
            translation: Vec3::new(0.01, -0.02, 0.03),
            ..HeadPose::from_degrees(12.0, -7.0, 4.0)
        },
        identity: Identity { face_width: 0.05, eye_size: -0.1, jaw_width: 0.08, ..Identity::NEUTRAL },
        ..params()
    };
    let s = g.generate(&p).unwrap();
    // The renderer's path: morph (here the basis), warp, pose, then the one `Camera` type.
    let mut anchors = g.model().anchors(&p.weights);
    g.identity_warp(&p.identity).apply_all(&mut anchors);
    let pose = p.pose.transform_about(g.model().head_pivot());
    for (i, a) in anchors.iter().enumerate() {
        let q = s.camera.project(pose.transform_point3(*a)).unwrap();
        assert!((q - s.landmarks.point(i)).length() < 1e-3, "point {i}: {q} vs {}", s.landmarks.point(i));
    }
    assert_eq!(s.camera, *g.camera());
    assert_eq!((s.truth, s.pose, s.identity), (p.weights, p.pose, p.identity));
}

#[test]
fn the_basis_moves_landmarks_linearly() {
    let g = face_support::generator();
    let at = |w: f32| {
        g.generate(&FaceParams { weights: Weights::NEUTRAL.with(Blendshape::JawOpen, w), ..params() })
    };
    let gap = |w: f32| {
        let l = at(w).unwrap().landmarks;
        l.point(66).y - l.point(62).y
    };
    assert!(gap(1.0) > gap(0.5) && gap(0.5) > gap(0.0));
    assert_eq!(g.model().moved_by(Blendshape::Puff, 1e-6), Vec::<usize>::new());
}

#[test]
fn same_seed_same_bytes_other_seed_other_noise() {
    let g = face_support::generator();
    let with = |seed: u64| {
        let p = FaceParams { noise: Noise::Pixels(1.0), seed, sample: 3, ..params() };
        format!("{:?}", g.generate(&p).unwrap().landmarks.points())
    };
    assert_eq!(with(5), with(5));
    assert_ne!(with(5), with(6));
}

#[test]
fn noise_sigma_is_within_3_percent_over_10k_samples() {
    let g = face_support::generator();
    let clean = g.generate(&params()).unwrap().landmarks;
    let iod = clean.interocular_distance();
    for (noise, sigma) in [(Noise::Pixels(1.5), 1.5), (Noise::Interocular(0.02), 0.02 * iod)] {
        let (mut sum, mut sum_sq, mut n) = (0.0f64, 0.0f64, 0usize);
        for sample in 0..10_000 {
            let s = g.generate(&FaceParams { noise, seed: 11, sample, ..params() }).unwrap();
            for (a, b) in s.landmarks.points().iter().zip(clean.points()) {
                for d in (*a - *b).to_array() {
                    sum += f64::from(d);
                    sum_sq += f64::from(d) * f64::from(d);
                    n += 1;
                }
            }
        }
        let mean = sum / n as f64;
        let measured = (sum_sq / n as f64 - mean * mean).sqrt();
        let ratio = measured / f64::from(sigma);
        assert!((ratio - 1.0).abs() < 0.03, "{noise:?}: σ {measured} vs {sigma}");
        assert!(mean.abs() < 0.01 * f64::from(sigma) * 10.0, "unbiased: {mean}");
    }
    // Coordinates are independent: x and y offsets of one point are uncorrelated.
    let xy: f64 = (0..20_000)
        .map(|s| {
            let o = noise::unit_offset(1, s, 7);
            f64::from(o.x * o.y)
        })
        .sum::<f64>()
        / 20_000.0;
    assert!(xy.abs() < 0.03, "{xy}");
}

#[test]
fn a_random_identity_changes_the_face_and_neutral_does_not() {
    let g = face_support::generator();
    let neutral = g.generate(&params()).unwrap().landmarks;
    let wide =
        g.generate(&FaceParams { identity: Identity { face_width: 0.1, ..Identity::NEUTRAL }, ..params() });
    let wide = wide.unwrap().landmarks;
    let width = |l: &yanimoji::Landmarks| l.point(16).x - l.point(0).x;
    assert!(width(&wide) > 1.05 * width(&neutral));
    let random = g.generate(&FaceParams { identity: Identity::random(1, 0), ..params() }).unwrap().landmarks;
    assert_ne!(random, neutral);
}

#[test]
fn points_behind_the_camera_are_an_error_not_a_panic() {
    let g = face_support::generator();
    let p = FaceParams {
        pose: HeadPose { translation: Vec3::new(0.0, 0.0, 2.0), ..HeadPose::FRONTAL },
        ..params()
    };
    assert!(g.generate(&p).is_err());
    let nan = FaceParams { pose: HeadPose::from_degrees(f32::NAN, 0.0, 0.0), ..params() };
    assert!(g.generate(&nan).is_err());
}

#[test]
fn silhouette_jaw_points_sit_on_the_occluding_contour() {
    // The ellipsoid has no jaw: below the cheeks its outline lies beyond the face patch (the chin
    // anchors are 2 cm above its bottom), and there the anchors stay; the cheeks turning away from
    // the camera always have their outline inside the patch.
    let g = face_support::generator();
    let mesh = face_support::mesh(96, 192);
    for yaw in [-30.0f32, 0.0, 15.0, 30.0] {
        let p = FaceParams {
            pose: HeadPose::from_degrees(yaw, 5.0, 0.0),
            contour: Contour::Silhouette,
            ..params()
        };
        let chosen = g.silhouette_vertices(&p);
        let pose = g.pose_transform(&p.pose);
        let eye = g.camera().position();
        let anchored = g.generate(&FaceParams { contour: Contour::Anchored, ..p }).unwrap().landmarks;
        let silhouette = g.generate(&p).unwrap().landmarks;
        let centre = anchored.point(30);
        for (j, v) in chosen.iter().enumerate() {
            let far_cheek = (yaw >= 15.0 && j >= 12) || (yaw <= -15.0 && j <= 4);
            let Some(v) = *v else {
                assert!(!far_cheek, "yaw {yaw} jaw {j}: no outline found on a cheek turning away");
                assert_eq!(silhouette.point(j), anchored.point(j));
                continue;
            };
            // The outline crossing's vertex: its normal within ~11° of perpendicular to the ray.
            let q = pose.transform_point3(mesh.positions[v as usize]);
            let n = pose.transform_vector3(mesh.normals[v as usize]);
            let cos = n.dot((q - eye).normalize());
            assert!(cos.abs() < ON_CONTOUR_COS, "yaw {yaw} jaw {j}: n·view = {cos}");
            // Never further inwards than the margin.
            let u = (anchored.point(j) - centre).normalize();
            let inwards = -(silhouette.point(j) - anchored.point(j)).dot(u);
            assert!(inwards < contour::MARGIN_PX + 0.5, "yaw {yaw} jaw {j}");
        }
    }
}

#[test]
fn silhouette_moves_far_side_points_out_to_the_outline() {
    let g = face_support::generator();
    let at = |contour| {
        let p = FaceParams { pose: HeadPose::from_degrees(30.0, 0.0, 0.0), contour, ..params() };
        g.generate(&p).unwrap().landmarks
    };
    let (anchored, silhouette) = (at(Contour::Anchored), at(Contour::Silhouette));
    // Yaw > 0 turns the face to image-right: the image-right jaw (16) turns away and is hidden
    // behind the cheek; its silhouette point lies farther out (image-right).
    assert!(silhouette.point(16).x > anchored.point(16).x + 5.0);
    for i in 17..68 {
        assert_eq!(silhouette.point(i), anchored.point(i), "only 0–16 move");
    }
    // Small pose changes move the contour a little (soft arg-max, no vertex hopping).
    let near = |yaw: f32| {
        let p = FaceParams {
            pose: HeadPose::from_degrees(yaw, 0.0, 0.0),
            contour: Contour::Silhouette,
            ..params()
        };
        g.generate(&p).unwrap().landmarks.point(14)
    };
    let steps: Vec<Vec2> = (0..20).map(|k| near(20.0 + 0.05 * k as f32)).collect();
    assert!(steps.windows(2).all(|w| w[0].distance(w[1]) < 0.6), "{steps:?}");
}

#[test]
fn a_mesh_without_triangles_keeps_the_anchors_and_bad_triangles_are_refused() {
    use yanimoji::face::{FaceModel, Generator, MeshBasis, ModelError};
    let anchors = face_support::template().map(|p| face_support::surface(p.x, p.y));
    let deltas = Box::new([[Vec3::ZERO; 68]; Blendshape::COUNT]);
    let points = MeshBasis { neutral: face_support::mesh(48, 96), ..MeshBasis::default() };
    let g = Generator::new(FaceModel::from_parts(anchors, deltas.clone(), None, &points).unwrap());
    let at = |contour| {
        let p = FaceParams { pose: HeadPose::from_degrees(30.0, 0.0, 0.0), contour, ..params() };
        g.generate(&p).unwrap().landmarks
    };
    assert_eq!(at(Contour::Silhouette), at(Contour::Anchored));
    let n = points.neutral.positions.len() as u32;
    let bad = MeshBasis { triangles: vec![[0, 1, n]], ..points };
    let err = FaceModel::from_parts(anchors, deltas, None, &bad).unwrap_err();
    assert!(matches!(&err, ModelError::Shape(m) if m.contains("past the")), "{err}");
}
