//! Our traversal against obvhs's `Bvh2::ray_traverse` (same triangle test) on random rays, for
//! fresh and refit BVHs: 0 mismatches; and packets against single rays: identical answers.

use glam::{Vec3, Vec3A};
use yanimoji::avatar::{Material, PosedMesh};
use yanimoji::bench_api::{hash, unit_f32};
use yanimoji::render::{shapes, BuildPreset, Scene};
use yanimoji::render::{Hit, Ray};

fn random_unit(i: u64, salt: u64) -> Vec3A {
    let u = |d: u64| unit_f32(hash(&[i, salt, d])) * 2.0 - 1.0;
    Vec3A::new(u(0), u(1), u(2)).normalize_or(Vec3A::X)
}

fn check(scene: &Scene, label: &str) {
    let (mut hits, mut mismatches) = (0, 0);
    for i in 0..20_000u64 {
        // Origins on a shell around the 0.1 m sphere, aimed near its centre; some start inside.
        let origin = random_unit(i, 1) * (0.05 + 0.25 * unit_f32(hash(&[i, 9])));
        let target = random_unit(i, 2) * 0.08;
        let ray = Ray::new(origin, (target - origin).normalize(), 0.0, f32::INFINITY);
        let ours = scene.intersect(&ray);
        let theirs = scene.intersect_with_obvhs(&ray);
        match (ours, theirs) {
            (None, None) => {}
            (Some(a), Some(b)) if a.t == b.t => hits += 1,
            _ => mismatches += 1,
        }
        if let Some(hit) = ours {
            let short = Ray::new(ray.origin, ray.direction, 0.0, hit.t * 0.999);
            let long = Ray::new(ray.origin, ray.direction, 0.0, hit.t * 1.001);
            assert!(
                !scene.occluded(&short) && scene.occluded(&long),
                "{label}: occlusion disagrees at ray {i}"
            );
        } else {
            assert!(!scene.occluded(&ray));
        }
    }
    assert_eq!(mismatches, 0, "{label}: {mismatches} mismatches ({hits} hits)");
    assert!(hits > 10_000, "{label}: the rays mostly hit ({hits})");
}

#[test]
fn our_traversal_agrees_with_obvhs_on_random_rays() {
    let (topology, posed) = shapes::bumpy_sphere(20_000);
    for preset in [BuildPreset::VeryFast, BuildPreset::Medium] {
        let mut scene = Scene::build_with(&topology, &posed, &[Material::default()], &[], preset);
        check(&scene, &format!("{preset:?} fresh"));
        // A morph: squash and twist, then refit.
        let morphed = PosedMesh {
            positions: posed
                .positions
                .iter()
                .map(|p| Vec3::new(p.x * 1.1 + 0.02 * p.y * 10.0, p.y * 0.8, p.z))
                .collect(),
            normals: posed.normals.clone(),
        };
        scene.update(&morphed);
        check(&scene, &format!("{preset:?} refit"));
    }
}

#[test]
fn refit_and_rebuild_see_the_same_surface() {
    let (topology, posed) = shapes::bumpy_sphere(5_000);
    let moved = PosedMesh {
        positions: posed.positions.iter().map(|p| *p * 1.3 + Vec3::new(0.01, 0.0, 0.0)).collect(),
        normals: posed.normals.clone(),
    };
    let mut refit = Scene::build(&topology, &posed, &[Material::default()], &[]);
    refit.update(&moved);
    let mut rebuilt = Scene::build(&topology, &posed, &[Material::default()], &[]);
    rebuilt.rebuild(&moved, BuildPreset::VeryFast);
    for i in 0..5_000u64 {
        let origin = random_unit(i, 3) * 0.4;
        let ray = Ray::new(origin, (-origin).normalize() + random_unit(i, 4) * 0.2, 0.0, f32::INFINITY);
        assert_eq!(refit.intersect(&ray).map(|h| h.t), rebuilt.intersect(&ray).map(|h| h.t), "ray {i}");
    }
}

/// Packets and single rays on the same rays: every hit identical (t, slot, barycentrics), every
/// occlusion answer identical.
fn check_packets(scene: &Scene, rays: &[Ray], label: &str) -> usize {
    let single: Vec<Option<Hit>> = rays.iter().map(|r| scene.intersect(r)).collect();
    let mut packed = vec![None; rays.len()];
    scene.intersect_many(rays, &mut packed);
    let differing = single.iter().zip(&packed).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "{label}: {differing} of {} closest hits differ", rays.len());
    let single_blocked: Vec<bool> = rays.iter().map(|r| scene.occluded(r)).collect();
    let mut blocked = vec![false; rays.len()];
    scene.occluded_many(rays, &mut blocked);
    assert_eq!(single_blocked, blocked, "{label}: occlusion differs");
    single.iter().filter(|h| h.is_some()).count()
}

/// Camera rays from one eye point through a grid, 4×4 block by block (as the renderer packs them).
fn camera_rays(eye: Vec3A, count_per_side: u32) -> Vec<Ray> {
    let mut rays = Vec::new();
    for by in (0..count_per_side).step_by(4) {
        for bx in (0..count_per_side).step_by(4) {
            for y in by..by + 4 {
                for x in bx..bx + 4 {
                    let s = |v: u32| (v as f32 + 0.5) / count_per_side as f32 * 0.3 - 0.15;
                    let target = Vec3A::new(s(x), s(y), 0.0);
                    rays.push(Ray::new(eye, (target - eye).normalize(), 0.0, f32::INFINITY));
                }
            }
        }
    }
    rays
}

#[test]
fn packets_answer_exactly_as_single_rays() {
    let (topology, posed) = shapes::bumpy_sphere(20_000);
    let mut scene = Scene::build(&topology, &posed, &[Material::default()], &[]);
    let primary = camera_rays(Vec3A::new(0.02, 0.03, 0.6), 96);
    assert!(check_packets(&scene, &primary, "camera") > 3_000, "most camera rays hit");
    // Shadow rays: one direction, from just above every camera hit, with a finite range too.
    let light = Vec3A::new(0.4, 0.7, 0.6).normalize();
    let shadow: Vec<Ray> = primary
        .iter()
        .filter_map(|r| scene.intersect(r).map(|h| r.at(h.t)))
        .enumerate()
        .map(|(i, p)| {
            let origin = p + (p.normalize() * 2e-4);
            Ray::new(origin, light, 0.0, if i % 3 == 0 { 0.02 } else { f32::INFINITY })
        })
        .collect();
    check_packets(&scene, &shadow, "shadow");
    // Parallel rays (one direction, as an orthographic camera or a sun): packets of them are
    // bounded as one beam, for closest hits too; some start inside the sphere, some have tmin > 0.
    let parallel: Vec<Ray> = camera_rays(Vec3A::new(0.02, 0.03, 0.6), 64)
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let origin =
                Vec3A::new(r.direction.x * 0.4, r.direction.y * 0.4, if i % 7 == 0 { 0.05 } else { 0.6 });
            Ray::new(origin, Vec3A::new(0.1, -0.05, -1.0), if i % 5 == 0 { 0.3 } else { 0.0 }, f32::INFINITY)
        })
        .collect();
    assert!(check_packets(&scene, &parallel, "parallel") > 1_000, "most parallel rays hit");
    // Incoherent rays, some from inside, with tmin > 0 on some, and a count that leaves a tail.
    let scattered: Vec<Ray> = (0..5_003u64)
        .map(|i| {
            let origin = random_unit(i, 5) * (0.05 + 0.25 * unit_f32(hash(&[i, 6])));
            let direction = (random_unit(i, 7) * 0.08 - origin).normalize();
            Ray::new(origin, direction, if i % 4 == 0 { 0.05 } else { 0.0 }, f32::INFINITY)
        })
        .collect();
    assert!(check_packets(&scene, &scattered, "scattered") > 2_000);
    scene.update(&PosedMesh {
        positions: posed.positions.iter().map(|p| Vec3::new(p.x * 1.2, p.y * 0.9, p.z)).collect(),
        normals: posed.normals.clone(),
    });
    check_packets(&scene, &primary, "camera after refit");
}

#[test]
fn exact_ties_go_to_the_same_triangle_whatever_the_order() {
    // Every triangle 12 times, more than a leaf holds: each hit is an exact tie between leaves,
    // which packets and single rays, visiting them in different orders, must settle the same way.
    let (mut topology, posed) = shapes::bumpy_sphere(1_000);
    let copies: Vec<[u32; 3]> = topology.triangles.iter().flat_map(|t| [*t; 12]).collect();
    topology.triangle_materials = vec![0; copies.len()];
    topology.triangles = copies;
    let scene = Scene::build(&topology, &posed, &[Material::default()], &[]);
    let rays = camera_rays(Vec3A::new(-0.03, 0.01, 0.5), 64);
    assert!(check_packets(&scene, &rays, "triangles 12 deep") > 1_000);
    for (i, ray) in rays.iter().enumerate() {
        assert_eq!(scene.intersect(ray), scene.intersect_brute_force(ray), "ray {i}: the least (t, slot)");
    }
}

#[test]
fn rays_in_the_mirror_plane_of_the_bundled_head_hit_it() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("avatars/yanimoji-head.glb");
    let avatar = yanimoji::avatar::load(&path).expect("bundled avatar");
    let posed = avatar.morph(&yanimoji::avatar::MorphWeights::default());
    let scene = Scene::build(avatar.topology(), &posed, avatar.materials(), avatar.textures());
    let (lo, hi) = posed.bounds().unwrap();
    let mut misses = Vec::new();
    for k in 1..200 {
        let y = lo.y + (hi.y - lo.y) * k as f32 / 200.0;
        // Straight on, and from an eye above and below (directions with y and z, no x).
        // Eyes just off the plane (a camera's rounding) with directions exactly in it or nearly.
        for eye_y in [y, hi.y + 0.3, lo.y - 0.2] {
            for (eye_x, dir_x) in
                [(0.0, 0.0), (-3.3e-10, 0.0), (3.3e-10, 0.0), (-3.3e-10, 1e-9), (2e-9, -1e-10)]
            {
                let eye = Vec3A::new(eye_x, eye_y, hi.z + 0.6);
                let direction = (Vec3A::new(0.0, y, 0.0) - eye).normalize();
                let ray = Ray::new(eye, Vec3A::new(dir_x, direction.y, direction.z), 0.0, f32::INFINITY);
                if scene.intersect(&ray).is_none() {
                    misses.push((y, eye_y, eye_x, dir_x));
                }
            }
        }
    }
    assert!(
        misses.is_empty(),
        "{} rays in or next to x = 0 missed: {:?}",
        misses.len(),
        &misses[..misses.len().min(5)]
    );
}
