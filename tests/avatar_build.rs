//! The bundled avatar: rebuilt bytes equal the committed file, and the geometry, targets and
//! landmark anchors hold the anatomy and symmetry the generator and the mapper rely on.

use glam::Vec3;
use yanimoji::avatar::build::{self, mirror_landmark, BuiltAvatar};
use yanimoji::{Blendshape, Weights};

const COMMITTED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/avatars/yanimoji-head.glb");

fn avatar() -> &'static BuiltAvatar {
    static AVATAR: std::sync::OnceLock<BuiltAvatar> = std::sync::OnceLock::new();
    AVATAR.get_or_init(build::build_avatar)
}

fn reflect(v: Vec3) -> Vec3 {
    Vec3::new(-v.x, v.y, v.z)
}

fn landmarks(weights: &Weights) -> Vec<Vec3> {
    avatar().landmarks(weights)
}

#[test]
fn rebuilding_reproduces_the_committed_file_byte_for_byte() {
    let committed = std::fs::read(COMMITTED).expect("avatars/yanimoji-head.glb is committed");
    let rebuilt = build::to_glb(avatar());
    assert!(
        rebuilt == committed,
        "rebuild differs: run `yanimoji avatar build --out avatars/yanimoji-head.glb`"
    );
}

#[test]
fn the_file_is_a_glb_with_six_primitives_and_51_named_targets_each() {
    let bytes = std::fs::read(COMMITTED).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes).expect("parses as glTF");
    let mesh = gltf.meshes().next().expect("one mesh");
    assert_eq!(mesh.primitives().count(), 6);
    for primitive in mesh.primitives() {
        assert_eq!(primitive.morph_targets().count(), Blendshape::COUNT);
    }
    let extras: serde_json::Value = serde_json::from_str(mesh.extras().as_ref().unwrap().get()).unwrap();
    let names: Vec<&str> =
        extras["targetNames"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
    let expected: Vec<&str> = Blendshape::ALL.iter().map(|b| b.seed_name()).collect();
    assert_eq!(names, expected);
    assert_eq!(names[0], "EyeBlink_L");
    let anchors = extras["landmarks"].as_array().unwrap();
    assert_eq!(anchors.len(), 68);
    for a in anchors {
        let p = a["primitive"].as_u64().unwrap() as usize;
        let t = a["triangle"].as_u64().unwrap() as usize;
        assert!(t < avatar().parts[p].triangles.len());
        let sum: f64 = a["barycentric"].as_array().unwrap().iter().map(|b| b.as_f64().unwrap()).sum();
        assert!((sum - 1.0).abs() < 1e-6);
    }
    let pivot = extras["headPivot"].as_array().unwrap();
    assert_eq!(pivot.len(), 3);
}

#[test]
fn the_head_has_enough_triangles_and_real_size() {
    let av = avatar();
    let triangles = av.triangle_count();
    assert!((10_000..=40_000).contains(&triangles), "{triangles} triangles");
    let names: Vec<&str> = av.parts.iter().map(|p| p.name).collect();
    assert_eq!(names, ["skin", "brows", "sclera", "iris", "pupil", "mouth"]);
    let neutral = landmarks(&Weights::NEUTRAL);
    let interocular = neutral[36].distance(neutral[45]);
    assert!((0.085..0.097).contains(&interocular), "outer eye corners {interocular} m apart");
    let mouth = neutral[48].distance(neutral[54]);
    assert!((0.05..0.066).contains(&mouth), "mouth corners {mouth} m apart");
    assert!(neutral[30].z - neutral[36].z > 0.025, "the nose stands in front of the eyes");
}

#[test]
fn the_neutral_mesh_is_mirror_symmetric_vertex_for_vertex() {
    for part in &avatar().parts {
        for (v, &m) in part.mirror.iter().enumerate() {
            let m = m as usize;
            assert_eq!(part.mirror[m] as usize, v, "{}: mirror map is an involution", part.name);
            assert_eq!(part.positions[m], reflect(part.positions[v]), "{} vertex {v}", part.name);
            assert_eq!(part.normals[m], reflect(part.normals[v]), "{} normal {v}", part.name);
        }
        let mut set: Vec<[u32; 3]> = part.triangles.iter().map(|&t| canonical(t)).collect();
        set.sort_unstable();
        for &[a, b, c] in &part.triangles {
            let mirrored =
                canonical([part.mirror[a as usize], part.mirror[c as usize], part.mirror[b as usize]]);
            assert!(
                set.binary_search(&mirrored).is_ok(),
                "{}: triangle {a},{b},{c} has no mirror",
                part.name
            );
        }
    }
}

fn canonical(t: [u32; 3]) -> [u32; 3] {
    let k = (0..3).min_by_key(|&k| t[k]).unwrap();
    [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
}

#[test]
fn left_and_right_targets_are_exact_mirror_images() {
    for shape in Blendshape::ALL {
        let other = shape.mirror();
        for part in &avatar().parts {
            let n = part.positions.len();
            let a = part.targets[shape.index()].dense_positions(n);
            let b = part.targets[other.index()].dense_positions(n);
            for v in 0..n {
                assert_eq!(
                    b[part.mirror[v] as usize],
                    reflect(a[v]),
                    "{shape:?} vs {other:?} on {} vertex {v}",
                    part.name
                );
            }
        }
    }
}

#[test]
fn every_target_moves_something_and_sided_ones_stay_on_their_side() {
    for shape in Blendshape::ALL {
        let skin = &avatar().parts[0];
        let moved = skin.targets[shape.index()].positions.iter().any(|d| d.length() > 1e-4)
            || avatar().parts[3].targets[shape.index()].positions.iter().any(|d| d.length() > 1e-4);
        assert!(moved, "{shape:?} moves nothing");
        let side = shape.side();
        if side != yanimoji::blendshape::Side::Centre {
            let t = &skin.targets[shape.index()];
            for (&i, d) in t.indices.iter().zip(&t.positions) {
                let x = skin.positions[i as usize].x;
                let wrong_side =
                    if side == yanimoji::blendshape::Side::Left { x < -0.006 } else { x > 0.006 };
                assert!(!(wrong_side && d.length() > 2e-4), "{shape:?} moves vertex {i} at x = {x} by {d}");
            }
        }
    }
}

#[test]
fn anchors_are_mirror_symmetric_and_anatomically_ordered() {
    let p = landmarks(&Weights::NEUTRAL);
    for i in 0..68 {
        let m = p[mirror_landmark(i)];
        assert!((m - reflect(p[i])).length() < 1e-7, "landmark {i} vs {}", mirror_landmark(i));
    }
    let min_y = |r: std::ops::Range<usize>| r.map(|i| p[i].y).fold(f32::MAX, f32::min);
    let max_y = |r: std::ops::Range<usize>| r.map(|i| p[i].y).fold(f32::MIN, f32::max);
    assert!(min_y(17..27) > max_y(36..48), "brows above eyes");
    assert!(min_y(36..48) > p[30].y, "eyes above the nose tip");
    assert!(p[30].y > p[33].y && p[33].y > max_y(48..68), "nose tip above nose base above mouth");
    assert!(min_y(48..68) > p[8].y, "mouth above chin");
    assert!((36..42).all(|i| p[i].x < 0.0) && (42..48).all(|i| p[i].x > 0.0), "36–41 image-left");
    assert!(p[36].x < p[39].x && p[42].x < p[45].x, "outer corners outside inner corners");
    assert!(p[37].y > p[41].y && p[38].y > p[40].y, "upper lid above lower lid");
    assert!(p[51].y > p[62].y && p[62].y > p[66].y && p[66].y > p[57].y, "lip contours stack");
    for i in 0..8 {
        // Down the outline towards the chin, never outwards, but from 0 (level with the eye
        // corners) to 1 the outline may still widen a little to the cheekbones.
        let widening_m = if i == 0 { 0.004 } else { 1e-4 };
        assert!(
            p[i].x <= p[i + 1].x + widening_m && p[i].y > p[i + 1].y,
            "jaw {i} → {} runs down to the chin",
            i + 1
        );
    }
    for i in 17..21 {
        assert!(p[i].x < p[i + 1].x, "brow {i} → {} runs inwards", i + 1);
    }
    for i in 27..30 {
        assert!(p[i].y > p[i + 1].y && p[i + 1].z > p[i].z, "nose bridge {i} → {} descends forwards", i + 1);
    }
}

#[test]
fn eye_blink_left_closes_the_plus_x_eye_only() {
    let open = landmarks(&Weights::NEUTRAL);
    let wink = landmarks(&Weights::NEUTRAL.with(Blendshape::EyeBlinkL, 1.0));
    for (upper, lower) in [(43, 47), (44, 46)] {
        assert!(open[upper].distance(open[lower]) > 0.005, "open eye gap {upper}–{lower}");
        assert!(
            wink[upper].distance(wink[lower]) < 2e-4,
            "closed lid {upper}–{lower}: {}",
            wink[upper].distance(wink[lower])
        );
    }
    for (upper, lower) in [(37, 41), (38, 40)] {
        assert!((wink[upper].distance(wink[lower]) - open[upper].distance(open[lower])).abs() < 1e-6);
    }
}

#[test]
fn eye_blink_covers_the_iris() {
    // At blink = 1 the upper lid reaches the lower lid along the whole slit, so no iris vertex may
    // be seen from the front: each lies behind the skin's frontal depth at its (x, y).
    let av = avatar();
    let posed = av.morph(&Weights::NEUTRAL.with(Blendshape::EyeBlinkL, 1.0));
    let skin = &posed[0];
    let iris = &posed[3];
    for &q in iris.iter().filter(|q| q.x > 0.0) {
        let in_front = av.parts[0].triangles.iter().any(|t| {
            let [a, b, c] = t.map(|i| skin[i as usize]);
            covers(a, b, c, q)
        });
        assert!(in_front, "iris point {q} visible through the closed lid");
    }
}

fn covers(a: Vec3, b: Vec3, c: Vec3, q: Vec3) -> bool {
    let d = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
    if d.abs() < 1e-12 {
        return false;
    }
    let u = ((b.x - q.x) * (c.y - q.y) - (c.x - q.x) * (b.y - q.y)) / d;
    let v = ((c.x - q.x) * (a.y - q.y) - (a.x - q.x) * (c.y - q.y)) / d;
    let w = 1.0 - u - v;
    u >= -1e-6 && v >= -1e-6 && w >= -1e-6 && u * a.z + v * b.z + w * c.z > q.z
}

#[test]
fn jaw_open_parts_the_inner_lips() {
    let closed = landmarks(&Weights::NEUTRAL);
    let open = landmarks(&Weights::NEUTRAL.with(Blendshape::JawOpen, 1.0));
    let gap = |p: &[Vec3]| p[62].distance(p[66]);
    assert!(gap(&open) > gap(&closed) + 0.02, "62–66 gap {} → {}", gap(&closed), gap(&open));
    assert!(open[8].y < closed[8].y - 0.012, "the chin drops: {} → {}", closed[8].y, open[8].y);
    assert!((open[30] - closed[30]).length() < 1e-6, "the nose stays");
}

#[test]
fn mouth_smile_right_raises_the_image_left_corner_48() {
    let neutral = landmarks(&Weights::NEUTRAL);
    let smile = landmarks(&Weights::NEUTRAL.with(Blendshape::MouthSmileR, 1.0));
    assert!(smile[48].y > neutral[48].y + 0.003, "48 rises");
    assert!(smile[48].x < neutral[48].x, "48 pulls outwards");
    assert!((smile[54] - neutral[54]).length() < 5e-4, "54 stays");
}

#[test]
fn normal_deltas_match_the_displaced_surface() {
    let av = avatar();
    for shape in [Blendshape::JawOpen, Blendshape::MouthSmileL, Blendshape::BrowsUC, Blendshape::Puff] {
        let posed = av.morph(&Weights::NEUTRAL.with(shape, 1.0));
        let part = &av.parts[0];
        let mut sums = vec![Vec3::ZERO; part.positions.len()];
        for t in &part.triangles {
            let [a, b, c] = t.map(|i| posed[0][i as usize]);
            let n = (b - a).cross(c - a);
            for &i in t {
                sums[i as usize] += n;
            }
        }
        let target = &part.targets[shape.index()];
        let mut normals = part.normals.clone();
        for (&i, &d) in target.indices.iter().zip(&target.normals) {
            normals[i as usize] += d;
        }
        let worst = sums
            .iter()
            .zip(&normals)
            .map(|(s, n)| 1.0 - s.normalize().dot(n.normalize()))
            .fold(0.0, f32::max);
        assert!(worst < 1e-3, "{shape:?}: normals off by 1 − cos = {worst}");
    }
}

#[test]
fn the_loader_reads_the_file_as_built() {
    let loaded = yanimoji::avatar::load(std::path::Path::new(COMMITTED)).expect("the bundled avatar loads");
    let built = avatar();
    let vertices: usize = built.parts.iter().map(|p| p.positions.len()).sum();
    assert_eq!(loaded.vertex_count(), vertices);
    assert_eq!(loaded.topology().triangles.len(), built.triangle_count());
    assert_eq!(loaded.head_pivot(), Some(built.head_pivot));
    let names: Vec<Option<Blendshape>> = loaded.morph_targets().iter().map(|t| t.blendshape).collect();
    assert_eq!(names, Blendshape::ALL.map(Some).to_vec());
    for weights in [
        Weights::NEUTRAL,
        Weights::NEUTRAL.with(Blendshape::EyeBlinkL, 1.0),
        Weights::NEUTRAL.with(Blendshape::JawOpen, 0.7).with(Blendshape::MouthSmileR, 0.5),
    ] {
        let from_file = loaded.morph_anchors(&weights.into()).expect("anchors present");
        let in_memory = built.landmarks(&weights);
        for i in 0..68 {
            assert!(
                from_file[i].distance(in_memory[i]) < 1e-6,
                "landmark {i}: {} vs {}",
                from_file[i],
                in_memory[i]
            );
        }
    }
}

#[test]
fn every_anchor_is_on_the_front_surface_and_no_two_coincide() {
    // Seen from the front (along −Z), the first skin or brow surface over each landmark's (x, y)
    // is the landmark itself: none sits on the back of the head or behind a lid or lip. Jaw points
    // on the outline may have no surface in front of them at all; they must still face forwards.
    let av = avatar();
    let p = landmarks(&Weights::NEUTRAL);
    let neutral = av.morph(&Weights::NEUTRAL);
    let neutral = &neutral;
    for (i, &q) in p.iter().enumerate() {
        assert!(q.z > 0.0, "landmark {i} at {q} is on the back half of the head");
        let front_z = [0usize, 1]
            .into_iter()
            .flat_map(|k| av.parts[k].triangles.iter().map(move |t| t.map(|v| neutral[k][v as usize])))
            .filter_map(|[a, b, c]| depth_over(a, b, c, q))
            .fold(f32::MIN, f32::max);
        // 1.5 mm: the brow strip stands up to 1.3 mm proud of the skin its edge anchors sit on.
        assert!(
            front_z - q.z < 0.0015,
            "landmark {i} at {q} is {} m behind the front surface",
            front_z - q.z
        );
    }
    for i in 0..68 {
        for j in i + 1..68 {
            assert!(p[i].distance(p[j]) > 5e-4, "landmarks {i} and {j} coincide at {}", p[i]);
        }
    }
}

/// The depth of triangle (a, b, c) at `q`'s (x, y), when its frontal projection holds it.
fn depth_over(a: Vec3, b: Vec3, c: Vec3, q: Vec3) -> Option<f32> {
    let d = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
    if d.abs() < 1e-12 {
        return None;
    }
    let u = ((b.x - q.x) * (c.y - q.y) - (c.x - q.x) * (b.y - q.y)) / d;
    let v = ((c.x - q.x) * (a.y - q.y) - (a.x - q.x) * (c.y - q.y)) / d;
    let w = 1.0 - u - v;
    (u >= -1e-6 && v >= -1e-6 && w >= -1e-6).then_some(u * a.z + v * b.z + w * c.z)
}
