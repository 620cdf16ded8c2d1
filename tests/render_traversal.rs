//! Our traversal against obvhs's `Bvh2::ray_traverse` (same triangle test) on random rays, for
//! fresh and refit BVHs: 0 mismatches.

use glam::{Vec3, Vec3A};
use yanimoji::avatar::{Material, PosedMesh};
use yanimoji::render::sampling::{hash, unit_f32};
use yanimoji::render::traverse::Ray;
use yanimoji::render::{shapes, BuildPreset, Scene};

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
