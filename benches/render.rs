//! Speed of the ray tracer (criterion): per-frame BVH update (refit vs rebuild per preset),
//! primary and shadow ray throughput (packets, single rays, obvhs's traversal), and a full
//! 512×512 16-spp direct frame. Mesh: the bundled avatar when it loads, else a 20k-triangle bumpy sphere.

use std::path::Path;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use yanimoji::avatar::{Material, PosedMesh, Texture, Topology};
use yanimoji::camera::Camera;
use yanimoji::render::Ray;
use yanimoji::render::{framing, lights, render, shapes, BuildPreset, Scene, Settings};

const SIZE: u32 = 512;
const TILE: u32 = 8;

struct Subject {
    name: &'static str,
    topology: Topology,
    neutral: PosedMesh,
    morphed: PosedMesh,
    materials: Vec<Material>,
    textures: Vec<Texture>,
}

fn subject() -> Subject {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("avatars/yanimoji-head.glb");
    if let Some(s) = avatar_subject(&path) {
        return s;
    }
    let (topology, neutral) = shapes::bumpy_sphere(20_000);
    let morphed = PosedMesh {
        positions: neutral
            .positions
            .iter()
            .map(|p| *p + Vec3::new(0.0, -0.3 * p.y.min(0.0), 0.0) * 0.2)
            .collect(),
        normals: neutral.normals.clone(),
    };
    let materials = vec![Material { metallic: 0.0, roughness: 0.5, ..Material::default() }];
    Subject { name: "bumpy-sphere-20k", topology, neutral, morphed, materials, textures: Vec::new() }
}

fn avatar_subject(path: &Path) -> Option<Subject> {
    if !path.exists() {
        return None;
    }
    let avatar = std::panic::catch_unwind(|| yanimoji::avatar::load(path)).ok()?.ok()?;
    let neutral = avatar.morph(&yanimoji::avatar::MorphWeights::default());
    let smile = yanimoji::Weights::parse_list("JawOpen=1,MouthSmile_L=1,MouthSmile_R=1").ok()?;
    let morphed = avatar.morph(&smile.into());
    Some(Subject {
        name: "bundled-avatar",
        topology: avatar.topology().clone(),
        neutral,
        morphed,
        materials: avatar.materials().to_vec(),
        textures: avatar.textures().to_vec(),
    })
}

/// The command's default framing (the whole head and neck in view).
fn camera_for(mesh: &PosedMesh) -> Camera {
    let (lo, hi) = mesh.bounds().expect("non-empty mesh");
    framing::front_camera(lo, hi, SIZE, SIZE)
}

/// A close-up in which the subject fills most of the frame (the ray benchmarks' view).
fn close_up(mesh: &PosedMesh) -> Camera {
    let (lo, hi) = mesh.bounds().expect("non-empty mesh");
    framing::front_camera_with(lo, hi, SIZE, SIZE, framing::DEFAULT_VERTICAL_FOV_DEG, 1.6)
}

fn pool() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap()
}

/// Camera rays through pixel centres, as the renderer orders them: tile by tile (8×8), and
/// inside a tile 4×4 block by 4×4 block, so consecutive runs of 16 are packets of neighbours.
fn primary_rays(camera: &Camera) -> Vec<Ray> {
    let mut rays = Vec::with_capacity((SIZE * SIZE) as usize);
    for ty in (0..SIZE).step_by(TILE as usize) {
        for tx in (0..SIZE).step_by(TILE as usize) {
            for by in (ty..ty + TILE).step_by(4) {
                for bx in (tx..tx + TILE).step_by(4) {
                    for y in by..by + 4 {
                        for x in bx..bx + 4 {
                            let (o, d) = camera.ray_through(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
                            rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
                        }
                    }
                }
            }
        }
    }
    rays
}

fn bench_update(c: &mut Criterion, s: &Subject) {
    let mut group = c.benchmark_group(format!("bvh_update/{}", s.name));
    group.sample_size(20).measurement_time(Duration::from_secs(3));
    let mut scene = Scene::build(&s.topology, &s.neutral, &s.materials, &s.textures);
    let mut flip = false;
    group.bench_function("refit", |b| {
        b.iter(|| {
            flip = !flip;
            scene.update(if flip { &s.morphed } else { &s.neutral });
        });
    });
    for preset in [BuildPreset::VeryFast, BuildPreset::Fast, BuildPreset::Medium, BuildPreset::Slow] {
        group.bench_function(BenchmarkId::new("rebuild", format!("{preset:?}")), |b| {
            b.iter(|| {
                flip = !flip;
                scene.rebuild(if flip { &s.morphed } else { &s.neutral }, preset);
            });
        });
    }
    group.finish();
}

fn bench_rays(c: &mut Criterion, s: &Subject) {
    let pool = pool();
    let camera = close_up(&s.neutral);
    let rays = primary_rays(&camera);
    let mut group = c.benchmark_group(format!("rays_2threads/{}", s.name));
    group.sample_size(15).measurement_time(Duration::from_secs(3));
    group.throughput(Throughput::Elements(rays.len() as u64));
    for preset in [BuildPreset::VeryFast, BuildPreset::Fast, BuildPreset::Medium, BuildPreset::Slow] {
        let mut scene = Scene::build_with(&s.topology, &s.neutral, &s.materials, &s.textures, preset);
        // Trace a morphed-and-refit BVH, as every frame after the first does.
        scene.update(&s.morphed);
        scene.update(&s.neutral);
        group.bench_function(BenchmarkId::new("primary_packets", format!("{preset:?}")), |b| {
            b.iter(|| {
                pool.install(|| {
                    rays.par_chunks(64)
                        .map(|t| {
                            let mut hits = [None; 64];
                            scene.intersect_many(t, &mut hits[..t.len()]);
                            hits.iter().filter(|h| h.is_some()).count()
                        })
                        .sum::<usize>()
                })
            });
        });
        group.bench_function(BenchmarkId::new("primary_single", format!("{preset:?}")), |b| {
            b.iter(|| {
                pool.install(|| {
                    rays.par_chunks(64)
                        .map(|t| t.iter().filter(|r| scene.intersect(r).is_some()).count())
                        .sum::<usize>()
                })
            });
        });
        if preset == BuildPreset::VeryFast {
            let hit_fraction =
                rays.iter().filter(|r| scene.intersect(r).is_some()).count() as f64 / rays.len() as f64;
            eprintln!("{}: {:.0} % of primary rays hit", s.name, 100.0 * hit_fraction);
            group.bench_function(BenchmarkId::new("primary_obvhs_traversal", format!("{preset:?}")), |b| {
                b.iter(|| {
                    pool.install(|| {
                        rays.par_chunks(64)
                            .map(|t| t.iter().filter(|r| scene.intersect_with_obvhs(r).is_some()).count())
                            .sum::<usize>()
                    })
                });
            });
        }
        // Shadow rays from every primary hit towards the key light (those facing it).
        let key = lights::default_lights()[0];
        let epsilon = yanimoji::bench_api::ray_epsilon(&scene);
        let shadow: Vec<Ray> = rays
            .iter()
            .filter_map(|r| {
                let hit = scene.intersect(r)?;
                let p = scene.surface(r, &hit);
                (p.geometric_normal.dot(key.direction_to_light) > 0.0).then(|| {
                    Ray::new(
                        p.position + p.geometric_normal * epsilon,
                        key.direction_to_light,
                        0.0,
                        f32::INFINITY,
                    )
                })
            })
            .collect();
        group.throughput(Throughput::Elements(shadow.len() as u64));
        group.bench_function(BenchmarkId::new("shadow_packets", format!("{preset:?}")), |b| {
            b.iter(|| {
                pool.install(|| {
                    shadow
                        .par_chunks(64)
                        .map(|t| {
                            let mut blocked = [false; 64];
                            scene.occluded_many(t, &mut blocked[..t.len()]);
                            blocked.iter().filter(|&&b| b).count()
                        })
                        .sum::<usize>()
                })
            });
        });
        group.bench_function(BenchmarkId::new("shadow_single", format!("{preset:?}")), |b| {
            b.iter(|| {
                pool.install(|| {
                    shadow
                        .par_chunks(64)
                        .map(|t| t.iter().filter(|r| scene.occluded(r)).count())
                        .sum::<usize>()
                })
            });
        });
        group.throughput(Throughput::Elements(rays.len() as u64));
    }
    group.finish();
}

fn bench_frame(c: &mut Criterion, s: &Subject) {
    let camera = camera_for(&s.neutral);
    let scene = Scene::build(&s.topology, &s.neutral, &s.materials, &s.textures);
    let settings = Settings { samples_per_pixel: 16, threads: Some(2), ..Settings::default() };
    let mut group = c.benchmark_group(format!("frame/{}", s.name));
    group.sample_size(10).measurement_time(Duration::from_secs(10));
    group.bench_function("direct_512x512_16spp", |b| {
        b.iter(|| render(&scene, &camera, &settings, &|_, _| {}).unwrap())
    });
    group.finish();
}

fn benches(c: &mut Criterion) {
    let s = subject();
    eprintln!("bench subject: {} ({} triangles)", s.name, s.topology.triangles.len());
    bench_update(c, &s);
    bench_rays(c, &s);
    bench_frame(c, &s);
}

criterion_group!(render_benches, benches);
criterion_main!(render_benches);
