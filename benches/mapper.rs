//! Seed mapper throughput: frames per second on one core, per smoothing mode, with the pose
//! compensation (default) and without it (`strict`) (target ≥ 1 M/s).

#[path = "../tests/mapper_common/mod.rs"]
mod face;

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use glam::Vec3;
use yanimoji::landmarks::Landmarks;
use yanimoji::mapper::{Mapper, OneEuroParams, Profile, Seed, Smoothing};

/// 1024 varied frames: jaw, smile and brow motion with small head turns, precomputed.
fn frames() -> Vec<(f64, Landmarks)> {
    (0..1024)
        .map(|i| {
            let phase = i as f32 * 0.05;
            let mut p = face::jaw_open(&face::neutral(), 10.0 * (1.0 + phase.sin()));
            p = face::corner_image_right(&p, 3.0 * (1.0 + phase.cos()), 1.5);
            p = face::moved(&p, &[17, 18, 19, 20, 21], Vec3::new(0.0, -2.0 * phase.sin(), 0.0));
            (i as f64 / 30.0, face::project(&p, 8.0 * phase.sin(), 4.0 * phase.cos(), 2.0))
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let frames = frames();
    let calibration = face::calibration();
    let mut group = c.benchmark_group("seed_map");
    group.throughput(Throughput::Elements(frames.len() as u64));
    for (name, smoothing, strict) in [
        ("none", Smoothing::None, false),
        ("average3", Smoothing::uniform(3), false),
        ("one_euro", Smoothing::OneEuro(OneEuroParams::default()), false),
        ("none_strict", Smoothing::None, true),
    ] {
        let seed = Seed::new(&Profile::default(), &calibration, &smoothing).unwrap();
        let mut seed = if strict { seed.strict() } else { seed };
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut acc = 0.0f32;
                for (t, lm) in &frames {
                    let out = seed.map(*t, black_box(lm));
                    acc += out.weights.as_array()[19] + out.pose.yaw;
                }
                seed.reset();
                acc
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
