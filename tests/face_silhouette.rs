//! The silhouette contour on the bundled avatar, checked against the renderer's BVH of the same
//! posed mesh: at turned and tilted poses each jaw point stays on its search ray and is either its
//! own visible anchor or on a visible outline with no face beyond it, the far side always reaches
//! the outline, and the jaw line winds once round the face centre without folding; frontal points
//! stay on the anchors; results are deterministic and glide with the pose.

mod bundled_support;

use glam::{Vec2, Vec3};
use yanimoji::avatar::MorphWeights;
use yanimoji::bench_api::generator_unit;
use yanimoji::camera::Camera;
use yanimoji::face::sequence::HeadBounds;
use yanimoji::face::{Contour, FaceParams, Identity, Preset};
use yanimoji::render::{Ray, Scene};
use yanimoji::{HeadPose, Landmarks};

use bundled_support::{avatar, generator};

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

    /// Distance to the first surface through pixel `px`.
    fn depth(&self, px: Vec2) -> Option<f32> {
        let (origin, direction) = self.camera.ray_through(px);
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

/// Where along `u` from `p` the visible surface first ends within `[from_px, to_px]` (0.1 px
/// steps): a hit followed by a miss or an occlusion step. Returns the distance and the depth just
/// inside.
fn outline_along(view: &View, p: Vec2, u: Vec2, from_px: f32, to_px: f32) -> Option<(f32, f32)> {
    let steps = ((to_px - from_px) / 0.1).round() as i32;
    let s = |k: i32| from_px + 0.1 * k as f32;
    (0..steps).find_map(|k| {
        let inside = view.depth(p + u * s(k))?;
        match view.depth(p + u * s(k + 1)) {
            Some(next) if next - inside < OCCLUSION_STEP_M => None,
            _ => Some((s(k), inside)),
        }
    })
}

/// A kept anchor on the far side of a turned head is visible and the surface runs on past it at
/// least this fraction of its distance from the centre without an outline: the chin tipped up or
/// rolled away shows its underside running on into the neck, whose own outline (40 % further out
/// at yaw −20°, pitch −15°, roll 10°) is not the jaw's.
const FAR_RUN_ON: f32 = 0.2;

/// Checks every jaw point of one pose: how many left their anchors, or what is wrong (all of it).
fn check_pose(params: &FaceParams) -> Result<usize, Vec<String>> {
    let g = generator();
    let view = View::of(params);
    let anchored = landmarks(params, Contour::Anchored);
    let silhouette = landmarks(params, Contour::Silhouette);
    let anchors_world = g.posed_anchors(params);
    let c = centre_px(params);
    let yaw = params.pose.yaw;
    let mut problems = Vec::new();
    let mut moved = 0;
    for (j, anchor_world) in anchors_world.iter().enumerate().take(17) {
        let (a, p) = (anchored.point(j), silhouette.point(j));
        let u = (a - c).normalize();
        let tag = format!("pose {:?} jaw {j}", params.pose);
        if u.perp_dot(p - c).abs() >= 0.05 {
            problems.push(format!("{tag}: off its search ray by {} px", u.perp_dot(p - c)));
        }
        if p == a {
            // A kept anchor is seen: the first surface along its ray is the anchor itself, or the
            // anchor is on the outline (within 2 px), where its ray grazes the surface.
            let own = anchor_world.distance(g.camera().position());
            let seen = view.depth(a).is_some_and(|d| (d - own).abs() < 1e-3);
            if !seen && outline_along(&view, a, u, -2.0, 2.0).is_none() {
                problems.push(format!("{tag}: anchor hidden"));
            }
            // On the far side of a turned head the outline is always found, unless the surface
            // runs on past the anchor.
            let far = (yaw >= 15.0 && j >= 9) || (yaw <= -15.0 && j <= 7);
            let run_on = (a - c).length() * FAR_RUN_ON;
            if far && !(seen && outline_along(&view, a, u, 0.0, run_on).is_none()) {
                problems.push(format!("{tag}: the far side kept its anchor short of the outline"));
            }
            continue;
        }
        moved += 1;
        // On a visible outline: within 1 px of p the visible surface ends.
        let Some((_, depth)) = outline_along(&view, p, u, -1.0, 1.0) else {
            problems.push(format!("{tag}: {p} is not on an outline"));
            continue;
        };
        // The outer outline: further out along the ray nothing lies at the face's depth.
        if let Some(k) = (15..400)
            .find(|k| view.depth(p + u * (0.1 * *k as f32)).is_some_and(|d| d - depth <= OCCLUSION_STEP_M))
        {
            problems.push(format!("{tag}: face surface {:.1} px beyond the point", 0.1 * k as f32));
        }
    }
    // The jaw line winds one way round the centre, less than a full turn: it cannot fold.
    let turns: Vec<f32> =
        (0..16).map(|j| (silhouette.point(j) - c).perp_dot(silhouette.point(j + 1) - c)).collect();
    if !(turns.iter().all(|t| *t < 0.0) || turns.iter().all(|t| *t > 0.0)) {
        problems.push(format!("pose {:?}: the jaw line turns back: {turns:?}", params.pose));
    }
    let total: f32 =
        (0..16).map(|j| (silhouette.point(j) - c).angle_to(silhouette.point(j + 1) - c).abs()).sum();
    if total >= std::f32::consts::TAU {
        problems.push(format!("pose {:?}: winds {total} rad", params.pose));
    }
    if problems.is_empty() {
        Ok(moved)
    } else {
        Err(problems)
    }
}

/// Checks every pose, then fails listing every problem found.
fn check_poses(poses: impl IntoIterator<Item = FaceParams>, min_moved_when_turned: usize) {
    let mut problems = Vec::new();
    let mut count = 0;
    for params in poses {
        count += 1;
        match check_pose(&params) {
            Ok(moved) if moved >= min_moved_when_turned || params.pose.yaw.abs() < 15.0 => {}
            Ok(moved) => {
                problems.push(format!("pose {:?}: only {moved} points found the outline", params.pose))
            }
            Err(found) => problems.extend(found),
        }
    }
    assert!(problems.is_empty(), "{} problems in {count} poses:\n{}", problems.len(), problems.join("\n"));
}

/// `(yaw, pitch, roll)` degrees drawn uniformly within `±bounds` by the crate's counter hash.
fn drawn_poses(stream: u64, count: u64, bounds: [f32; 3]) -> impl Iterator<Item = (f32, f32, f32)> {
    let draw = move |k: u64, bound: f32| (2.0 * generator_unit(7, stream, k) as f32 - 1.0) * bound;
    (0..count).map(move |i| (draw(3 * i, bounds[0]), draw(3 * i + 1, bounds[1]), draw(3 * i + 2, bounds[2])))
}

fn at_pose((yaw, pitch, roll): (f32, f32, f32)) -> FaceParams {
    FaceParams { pose: HeadPose::from_degrees(yaw, pitch, roll), ..FaceParams::default() }
}

/// The poses checked: yaw −30…30 in 10° steps × pitch −15, 0, 15 (roll 0), roll ±10 at a few
/// turns and tilts, and 20 drawn within the sequence's head bounds (±25° yaw, ±15° pitch, ±10°
/// roll).
fn poses() -> Vec<(f32, f32, f32)> {
    let mut poses = Vec::new();
    for yaw in [-30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0] {
        for pitch in [-15.0, 0.0, 15.0] {
            poses.push((yaw, pitch, 0.0));
        }
    }
    for roll in [-10.0, 10.0] {
        poses.extend([
            (0.0, 0.0, roll),
            (25.0, -10.0, roll),
            (-20.0, 10.0, roll),
            (30.0, 15.0, roll),
            (-30.0, -15.0, roll),
        ]);
    }
    let b = HeadBounds::default();
    poses.extend(drawn_poses(0, 20, [b.yaw_deg, b.pitch_deg, b.roll_deg]));
    poses
}

#[test]
fn turned_and_tilted_jaw_points_are_visible_on_the_outer_outline_and_do_not_fold() {
    check_poses(poses().into_iter().map(at_pose), 4);
}

/// A wider sweep (5° grid over yaw ±30, pitch ±15, roll −10/0/10, and 300 drawn poses, roll ±10):
/// 573 poses, 7 s in release. `cargo test --release --test face_silhouette -- --ignored`.
#[test]
#[ignore = "a slow sweep for changes to the rule; the default test covers the same ranges"]
fn wide_pose_sweep() {
    let mut poses = Vec::new();
    for yaw in -6..=6 {
        for pitch in -3..=3 {
            for roll in [-10.0, 0.0, 10.0] {
                poses.push((5.0 * yaw as f32, 5.0 * pitch as f32, roll));
            }
        }
    }
    poses.extend(drawn_poses(1, 300, [30.0, 15.0, 10.0]));
    check_poses(poses.into_iter().map(at_pose), 4);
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
        check_poses([params], 0);
    }
}

#[test]
fn frontal_points_stay_on_the_anchors_which_are_the_outline() {
    let params = FaceParams::default();
    check_poses([params], 0);
    let (anchored, silhouette) =
        (landmarks(&params, Contour::Anchored), landmarks(&params, Contour::Silhouette));
    // The avatar's jaw anchors lie on its frontal outline: 0 and 16 up to 1.7 px inside it (the
    // face's edge in front of the ears, measured by ray casting), 7 and 9 beside the chin up to
    // 2.8 px (the frontmost skin by the outline's arc, where the jaw turns under).
    for j in 0..17 {
        let d = anchored.point(j).distance(silhouette.point(j));
        assert!(d < 3.0, "frontal jaw {j} moved {d} px");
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
fn silhouette_and_outline_points_glide_from_frontal_to_turned() {
    // Across the turn where the near cheek's outline gives way to the face's back border.
    let at = |yaw: f32, contour: Contour| {
        landmarks(
            &FaceParams { pose: HeadPose::from_degrees(yaw, 3.0, 0.0), ..FaceParams::default() },
            contour,
        )
    };
    let mut largest = 0.0_f32;
    for contour in [Contour::Silhouette, Contour::Outline] {
        let frames: Vec<Landmarks> = (0..=120).map(|k| at(0.25 * k as f32, contour)).collect();
        for pair in frames.windows(2) {
            for j in 0..17 {
                largest = largest.max(pair[0].point(j).distance(pair[1].point(j)));
            }
        }
    }
    // An outline rising from inside an anchor is taken once within 3 px of it (the search's
    // margin), a step of up to 3 px; the spread shares it out. A lost crossing, or the back border
    // giving out where it meets the outer radius, hopped 9–20 px (the silhouette 19 px at 26.5°).
    assert!(largest < 3.5, "a jaw point hops {largest} px for 0.25° of yaw");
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

/// Whether `outline`'s points `first + 1 .. last` lie on the polyline through `silhouette`'s
/// points `first ..= last` at k/8 of its length, with both ends equal, all within `tolerance_px`:
/// the problems found.
fn spread_along(
    silhouette: &Landmarks,
    outline: &Landmarks,
    (first, last): (usize, usize),
    tolerance_px: f32,
) -> Vec<String> {
    let mut problems = Vec::new();
    for j in [first, last] {
        if outline.point(j).distance(silhouette.point(j)) > tolerance_px {
            problems.push(format!("end {j} moved"));
        }
    }
    // Each point's distance along the silhouette's polyline, which must be k/8 of it.
    let line: Vec<Vec2> = (first..=last).map(|j| silhouette.point(j)).collect();
    let length: f32 = line.windows(2).map(|w| w[0].distance(w[1])).sum();
    let along = |p: Vec2| {
        let mut walked = 0.0;
        let mut best = (f32::MAX, 0.0);
        for w in line.windows(2) {
            let seg = w[1] - w[0];
            let t = ((p - w[0]).dot(seg) / seg.length_squared().max(1e-12)).clamp(0.0, 1.0);
            let off = (w[0] + seg * t).distance(p);
            if off < best.0 {
                best = (off, walked + t * seg.length());
            }
            walked += seg.length();
        }
        best
    };
    for k in 1..8 {
        let (off, at) = along(outline.point(first + k));
        if off > tolerance_px.max(1e-3) {
            problems.push(format!("point {} is {off} px off the silhouette's line", first + k));
        }
        if (at - length * k as f32 / 8.0).abs() > tolerance_px.max(1e-2) {
            problems.push(format!("point {} at {at} of {length}", first + k));
        }
    }
    problems
}

#[test]
fn the_outline_contour_is_the_silhouette_spread_evenly_where_the_face_has_an_outline() {
    let frontal = FaceParams::default();
    let (silhouette, outline) =
        (landmarks(&frontal, Contour::Silhouette), landmarks(&frontal, Contour::Outline));
    // Frontal, the face's back border lies just past the outline beside the eyes (within 0.2 px).
    for half in [(0, 8), (8, 16)] {
        let problems = spread_along(&silhouette, &outline, half, 0.5);
        assert!(problems.is_empty(), "frontal {half:?}: {problems:?}");
    }
    for (yaw, pitch) in [(25.0, 5.0), (-30.0, -10.0), (30.0, 0.0), (-15.0, 10.0)] {
        let params = FaceParams { pose: HeadPose::from_degrees(yaw, pitch, 0.0), ..FaceParams::default() };
        let (silhouette, outline) =
            (landmarks(&params, Contour::Silhouette), landmarks(&params, Contour::Outline));
        for j in 17..68 {
            assert_eq!(outline.point(j), silhouette.point(j), "yaw {yaw}: {j} is not a jaw point");
        }
        // The far side's outline is the silhouette's.
        let far = if yaw > 0.0 { (8, 16) } else { (0, 8) };
        let problems = spread_along(&silhouette, &outline, far, 0.0);
        assert!(problems.is_empty(), "yaw {yaw}, pitch {pitch}, far side: {problems:?}");
    }
}

#[test]
fn on_the_near_side_the_outline_runs_on_past_the_kept_anchors_to_where_the_face_ends() {
    let c_of = |params: &FaceParams| centre_px(params);
    for yaw in [20.0_f32, 30.0, -20.0, -30.0] {
        let params = FaceParams { pose: HeadPose::from_degrees(yaw, 0.0, 0.0), ..FaceParams::default() };
        let (anchored, silhouette, outline) = (
            landmarks(&params, Contour::Anchored),
            landmarks(&params, Contour::Silhouette),
            landmarks(&params, Contour::Outline),
        );
        let view = View::of(&params);
        let c = c_of(&params);
        // The upper near-side points, beside the eye and the cheekbone.
        let near: [usize; 3] = if yaw > 0.0 { [0, 1, 2] } else { [16, 15, 14] };
        for j in near {
            assert_eq!(silhouette.point(j), anchored.point(j), "yaw {yaw}: the silhouette keeps anchor {j}");
            let (kept, out) = ((anchored.point(j) - c).length(), (outline.point(j) - c).length());
            assert!(out > kept + 4.0, "yaw {yaw}: point {j} at {out} px from the centre, its anchor {kept}");
            assert!(view.depth(outline.point(j)).is_some(), "yaw {yaw}: point {j} is off the head");
        }
        // The end point stays on its anchor's ray (the spread moves only 1–7 and 9–15).
        let end = near[0];
        let u = (anchored.point(end) - c).normalize();
        assert!(u.perp_dot(outline.point(end) - c).abs() < 0.05, "yaw {yaw}: end {end} off its ray");
    }
}
