//! Morph speed: the whole mesh (target ≤ 1 ms) and the 68 anchors only (target ≤ 5 µs), on the
//! bundled avatar when `avatars/yanimoji-head.glb` exists, and always on a synthetic 20k-triangle
//! grid face with 51 sparse targets (each moving ~400 of its 10 201 vertices).

#[path = "../tests/avatar_support/mod.rs"]
mod avatar_support;

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use yanimoji::avatar::{self, Avatar, MorphWeights, PosedMesh};
use yanimoji::{Blendshape, Weights};

/// All 51 shapes at distinct nonzero weights: the worst case (no target skipped).
fn all_weights() -> MorphWeights {
    Weights::from_array(std::array::from_fn(|i| 0.1 + 0.8 * (i as f32 / 50.0))).into()
}

/// A typical expression: a handful of shapes.
fn smile() -> MorphWeights {
    Weights::NEUTRAL
        .with(Blendshape::MouthSmileL, 0.8)
        .with(Blendshape::MouthSmileR, 0.8)
        .with(Blendshape::JawOpen, 0.3)
        .with(Blendshape::CheekSquintL, 0.4)
        .with(Blendshape::CheekSquintR, 0.4)
        .into()
}

fn bench_avatar(c: &mut Criterion, label: &str, avatar: &Avatar) {
    let mut posed = PosedMesh::default();
    for (name, weights) in [("all51", all_weights()), ("smile", smile())] {
        c.bench_function(&format!("{label}/morph_into/{name}"), |b| {
            b.iter(|| avatar.morph_into(black_box(&weights), &mut posed));
        });
        c.bench_function(&format!("{label}/morph_anchors/{name}"), |b| {
            b.iter(|| avatar.morph_anchors(black_box(&weights)));
        });
    }
    let weights = all_weights();
    c.bench_function(&format!("{label}/morph_alloc/all51"), |b| b.iter(|| avatar.morph(black_box(&weights))));
}

fn morph(c: &mut Criterion) {
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("avatars/yanimoji-head.glb");
    if bundled.exists() {
        let avatar = avatar::load(&bundled).expect("the bundled avatar loads");
        bench_avatar(c, "bundled", &avatar);
    }
    let dir = avatar_support::temp_dir("bench-morph");
    let path = avatar_support::grid_face(100, 51).write_glb(dir.path(), "grid.glb");
    let avatar = avatar::load(&path).expect("the synthetic grid loads");
    assert_eq!(avatar.topology().triangles.len(), 20_000);
    bench_avatar(c, "grid20k", &avatar);
}

criterion_group!(benches, morph);
criterion_main!(benches);
