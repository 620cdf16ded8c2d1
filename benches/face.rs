//! Generator throughput: single-frame samples per second on one core, anchored, silhouette and
//! outline contours, on the bundled avatar when it is present and on the synthetic test head (an
//! 18k-vertex ellipsoid) always. Targets: ≥ 100k/s anchored, ≥ 5k/s silhouette
//! (and outline, the same search).

#[path = "../tests/face_support/mod.rs"]
mod face_support;

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use yanimoji::face::{Contour, FaceParams, Generator, Noise, Preset};
use yanimoji::HeadPose;

fn samples(c: &mut Criterion, name: &str, generator: &Generator) {
    let mut group = c.benchmark_group(name);
    group.throughput(Throughput::Elements(1));
    for contour in [Contour::Anchored, Contour::Silhouette, Contour::Outline] {
        let mut k = 0u64;
        group.bench_function(format!("{contour:?}"), |b| {
            b.iter(|| {
                k += 1;
                let params = FaceParams {
                    weights: Preset::ALL[(k % 12) as usize].weights(),
                    pose: HeadPose::from_degrees((k % 41) as f32 - 20.0, 5.0, -3.0),
                    noise: Noise::Pixels(1.0),
                    contour,
                    seed: 1,
                    sample: k,
                    ..FaceParams::default()
                };
                black_box(generator.generate(black_box(&params)))
            });
        });
    }
    group.finish();
}

fn bench(c: &mut Criterion) {
    samples(c, "face_synthetic_head", &face_support::generator());
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("avatars/yanimoji-head.glb");
    if bundled.exists() {
        let avatar = yanimoji::avatar::load(&bundled).expect("the bundled avatar loads");
        samples(c, "face_bundled_avatar", &Generator::from_avatar(&avatar).expect("it has anchors"));
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
