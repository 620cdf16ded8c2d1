//! The silhouette contour on the bundled avatar, checked against the renderer's BVH of the same
//! posed mesh: at turned and tilted poses each jaw point stays on its search ray and is either its
//! own visible anchor or on a visible outline with no face beyond it, the far side always reaches
//! the outline, and the jaw line winds once round the face centre without folding; frontal points
//! stay on the anchors; results are deterministic and glide with the pose.

use std::path::Path;
use std::sync::OnceLock;

use glam::{Vec2, Vec3};
use yanimoji::avatar::{Avatar, MorphWeights};
use yanimoji::camera::Camera;
use yanimoji::face::{Contour, FaceParams, Generator, Identity, Preset};
use yanimoji::render::{traverse::Ray, Scene};
use yanimoji::{HeadPose, Landmarks};

fn avatar() -> &'static Avatar {
    static AVATAR: OnceLock<Avatar> = OnceLock::new();
    AVATAR.get_or_init(|| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("avatars/yanimoji-head.glb");
        yanimoji::avatar::load(&path).expect("the bundled avatar loads")
    })
}

fn generator() -> &'static Generator {
    static GENERATOR: OnceLock<Generator> = OnceLock::new();
    GENERATOR.get_or_init(|| Generator::from_avatar(avatar()).expect("the bundled avatar has anchors"))
}

/// A depth step this large (metres) along a ray is an occlusion: the face ends there and what lies
/// beyond (ear, neck, back of the head) is behind it. The face surface itself never steps this far
/// between rays 0.1 px apart, even at grazing angles (≤ 3 mm measured on this avatar); the
/// smallest occlusion met, the jaw over the neck with the mouth open, steps 9.6 mm.
const OCCLUSION_STEP_M: f32 = 0.005;

/// The renderer's view of one pose: the morphed, posed mesh in its BVH, and the camera.
struct View {
    scene: Scene,
    camera: Camera,
}

impl View {
    fn of(params: &FaceParams) -> Self {
        let g = generator();
        let mut mesh = avatar().morph(&MorphWeights::from(params.weights));
        g.identity_warp(&params.identity).warp_mesh(&mut mesh);
        let posed = mesh.transformed(&g.pose_transform(&params.pose));
        let a = avatar();
        Self { scene: Scene::build(a.topology(), &posed, a.materials(), a.textures()), camera: *g.camera() }
    }

    /// Distance to the first surface through pixel `px` (nudged off the exact mid-plane, where a
    /// ray through the seam's vertices can slip between its triangles).
    fn depth(&self, px: Vec2) -> Option<f32> {
        let (origin, direction) = self.camera.ray_through(px + Vec2::new(0.013, 0.0));
        self.scene.intersect(&Ray::new(origin, direction, 0.0, f32::INFINITY)).map(|h| h.t)
    }
}

/// The contour's face centre (on the mid-plane at the nose tip's height, at the jaw ends' depth),
/// posed and projected: where the search rays start.
fn centre_px(params: &FaceParams) -> Vec2 {
    let g = generator();
    let a = g.model().neutral_anchors();
    let centre = Vec3::new(0.5 * (a[0].x + a[16].x), a[30].y, 0.5 * (a[0].z + a[16].z));
    let warped = g.identity_warp(&params.identity).apply(centre);
    g.camera().project(g.pose_transform(&params.pose).transform_point3(warped)).unwrap()
}

fn landmarks(params: &FaceParams, contour: Contour) -> Landmarks {
    generator().generate(&FaceParams { contour, ..*params }).unwrap().landmarks
}

/// Where along `u` near `p` (within ±`window_px`) the visible surface ends: a hit followed by a
/// miss or an occlusion step. Returns the depth just inside.
fn outline_near(view: &View, p: Vec2, u: Vec2, window_px: f32) -> Option<f32> {
    let steps = (2.0 * window_px / 0.1).round() as i32;
    let at = |k: i32| p + u * (-window_px + 0.1 * k as f32);
    (0..steps).find_map(|k| {
        let inside = view.depth(at(k))?;
        match view.depth(at(k + 1)) {
            Some(next) if next - inside < OCCLUSION_STEP_M => None,
            _ => Some(inside),
        }
    })
}

/// Checks every jaw point of one pose; returns how many left their anchors.
fn check_pose(params: &FaceParams) -> usize {
    let g = generator();
    let view = View::of(params);
    let anchored = landmarks(params, Contour::Anchored);
    let silhouette = landmarks(params, Contour::Silhouette);
    let anchors_world = g.posed_anchors(params);
    let c = centre_px(params);
    let yaw = params.pose.yaw;
    let mut moved = 0;
    for (j, anchor_world) in anchors_world.iter().enumerate().take(17) {
        let (a, p) = (anchored.point(j), silhouette.point(j));
        let u = (a - c).normalize();
        let tag = format!("pose {:?} jaw {j}", params.pose);
        assert!(u.perp_dot(p - c).abs() < 0.05, "{tag}: off its search ray by {} px", u.perp_dot(p - c));
        if p == a {
            // A kept anchor is seen: the first surface along its ray is the anchor itself, or the
            // anchor is on the outline (within 2 px), where its ray grazes the surface.
            let own = anchor_world.distance(g.camera().position());
            let seen = view.depth(a).is_some_and(|d| (d - own).abs() < 1e-3);
            assert!(seen || outline_near(&view, a, u, 2.0).is_some(), "{tag}: anchor hidden");
            // On the far side of a turned head the outline is always found.
            let far = (yaw >= 15.0 && j >= 9) || (yaw <= -15.0 && j <= 7);
            assert!(!far, "{tag}: the far side kept its (hidden) anchor");
            continue;
        }
        moved += 1;
        // On a visible outline: within 1 px of p the visible surface ends.
        let depth =
            outline_near(&view, p, u, 1.0).unwrap_or_else(|| panic!("{tag}: {p} is not on an outline"));
        // The outer outline: further out along the ray nothing lies at the face's depth.
        for k in 15..400 {
            let q = p + u * (0.1 * k as f32);
            if let Some(d) = view.depth(q) {
                assert!(
                    d - depth > OCCLUSION_STEP_M,
                    "{tag}: face surface {:.1} px beyond the point",
                    0.1 * k as f32
                );
            }
        }
    }
    // The jaw line winds one way round the centre, less than a full turn: it cannot fold.
    let turns: Vec<f32> =
        (0..16).map(|j| (silhouette.point(j) - c).perp_dot(silhouette.point(j + 1) - c)).collect();
    assert!(
        turns.iter().all(|t| *t < 0.0) || turns.iter().all(|t| *t > 0.0),
        "pose {:?}: the jaw line turns back: {turns:?}",
        params.pose
    );
    let total: f32 =
        (0..16).map(|j| (silhouette.point(j) - c).angle_to(silhouette.point(j + 1) - c).abs()).sum();
    assert!(total < std::f32::consts::TAU, "pose {:?}: winds {total} rad", params.pose);
    moved
}

#[test]
fn turned_and_tilted_jaw_points_are_visible_on_the_outer_outline_and_do_not_fold() {
    for (yaw, pitch, roll) in [
        (-30.0, 0.0, 0.0),
        (-20.0, 0.0, 0.0),
        (20.0, 0.0, 0.0),
        (30.0, 0.0, 0.0),
        (0.0, 15.0, 0.0),
        (0.0, -15.0, 0.0),
        (25.0, -10.0, 6.0),
    ] {
        let params = FaceParams { pose: HeadPose::from_degrees(yaw, pitch, roll), ..FaceParams::default() };
        let moved = check_pose(&params);
        assert!(moved >= 4, "pose {:?}: only {moved} points found the outline", params.pose);
    }
}

#[test]
fn expressions_and_identities_keep_the_rule() {
    for (k, (preset, yaw)) in
        [(Preset::Surprise, 28.0), (Preset::JawLeft, -22.0), (Preset::Smile, 18.0), (Preset::Kiss, -30.0)]
            .into_iter()
            .enumerate()
    {
        let params = FaceParams {
            weights: preset.weights(),
            pose: HeadPose::from_degrees(yaw, 4.0, 0.0),
            identity: if k % 2 == 1 { Identity::random(11, k as u64) } else { Identity::NEUTRAL },
            ..FaceParams::default()
        };
        check_pose(&params);
    }
}

#[test]
fn frontal_points_stay_on_the_anchors_which_are_the_outline() {
    let params = FaceParams::default();
    check_pose(&params);
    let (anchored, silhouette) =
        (landmarks(&params, Contour::Anchored), landmarks(&params, Contour::Silhouette));
    // The avatar's jaw anchors lie on its frontal outline, 0 and 16 up to 1.7 px inside it (the
    // face's edge in front of the ears, measured by ray casting).
    for j in 0..17 {
        let d = anchored.point(j).distance(silhouette.point(j));
        assert!(d < 2.0, "frontal jaw {j} moved {d} px");
    }
}

#[test]
fn silhouette_points_glide_with_the_pose() {
    let at = |yaw: f32| {
        landmarks(
            &FaceParams { pose: HeadPose::from_degrees(yaw, 3.0, 0.0), ..FaceParams::default() },
            Contour::Silhouette,
        )
    };
    let frames: Vec<Landmarks> = (0..40).map(|k| at(24.0 + 0.05 * k as f32)).collect();
    for pair in frames.windows(2) {
        for j in 0..17 {
            let step = pair[0].point(j).distance(pair[1].point(j));
            assert!(step < 0.5, "jaw {j} hops {step} px for 0.05° of yaw");
        }
    }
}

#[test]
fn same_parameters_same_points_on_any_thread_and_after_other_samples() {
    let params = |yaw: f32| FaceParams {
        weights: Preset::Fear.weights(),
        pose: HeadPose::from_degrees(yaw, -7.0, 2.0),
        contour: Contour::Silhouette,
        ..FaceParams::default()
    };
    let bits = |l: Landmarks| l.points().map(|p| p.to_array().map(f32::to_bits));
    let first = bits(generator().generate(&params(27.0)).unwrap().landmarks);
    let _other = generator().generate(&params(-12.0)).unwrap();
    assert_eq!(bits(generator().generate(&params(27.0)).unwrap().landmarks), first);
    let elsewhere = std::thread::spawn(move || bits(generator().generate(&params(27.0)).unwrap().landmarks));
    assert_eq!(elsewhere.join().unwrap(), first);
}
