//! Speed of `mapper::Solve` on the bundled avatar: one frame fitted cold (from the calibrated
//! pose, independent random frames) and warm (from the previous frame of a generated sequence),
//! without and with the shipped detector profile (its 40 error modes add 40 dense columns), and
//! warm through the profile on what dlib found on the renders of a sequence (the profile's real
//! use: the generator's anchors do not drift as dlib's points do, so through the profile a quarter
//! of their warm frames are re-solved cold).
//! Target: ≥ 20k frames/s on one core, warm.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use yanimoji::face::{FaceParams, Generator, Identity, RandomExpression, Sequence, SequenceSpec};
use yanimoji::mapper::solve::{DetectorProfile, Solve, SolveSettings};
use yanimoji::mapper::Mapper;
use yanimoji::pose::HeadPose;

fn bench(c: &mut Criterion) {
    let avatar =
        yanimoji::avatar::load(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH)).expect("bundled avatar");
    let generator = Generator::from_avatar(&avatar).expect("anchors");
    let identity = Identity::random(3, 0);
    let lead_in: Vec<_> = (0..30)
        .map(|k| {
            generator
                .generate(&FaceParams { identity, sample: k, ..FaceParams::default() })
                .unwrap()
                .landmarks
        })
        .collect();
    let frames: Vec<_> = (0..64_u64)
        .map(|i| {
            let params = FaceParams {
                weights: RandomExpression::default().draw(9, i),
                pose: HeadPose::from_degrees(
                    20.0 * (i as f32 * 0.3).sin(),
                    10.0 * (i as f32 * 0.2).cos(),
                    3.0,
                ),
                identity,
                ..FaceParams::default()
            };
            generator.generate(&params).unwrap().landmarks
        })
        .collect();
    let profile = std::sync::Arc::new(DetectorProfile::shipped());
    let solvers = [
        ("", Solve::new(generator.model().landmarks().clone(), generator.camera(), SolveSettings::default())),
        (
            "_profile",
            Solve::with_detector_profile(
                generator.model().landmarks().clone(),
                generator.camera(),
                SolveSettings::detected(),
                profile,
            )
            .expect("the shipped profile is the bundled avatar's"),
        ),
    ];
    // Warm starts only help where frames follow each other: a generated 30 fps sequence.
    let sequence = Sequence::new(SequenceSpec { frames: 94, seed: 4, ..SequenceSpec::default() }).unwrap();
    let smooth: Vec<_> = sequence
        .frames()
        .skip(30)
        .map(|f| {
            let params = FaceParams { weights: f.weights, pose: f.pose, identity, ..FaceParams::default() };
            generator.generate(&params).unwrap().landmarks
        })
        .collect();
    let detected_sequence = detected_sequence();
    let mut detected_solve = solvers[1].1.clone();
    for (suffix, mut solve) in solvers {
        solve.calibrate(&lead_in);
        let mut group = c.benchmark_group("solve");
        group.throughput(Throughput::Elements(frames.len() as u64));
        group.bench_function(format!("cold_64_frames{suffix}"), |b| {
            b.iter(|| frames.iter().map(|f| solve.solve_single(f).weights.as_array()[19]).sum::<f32>())
        });
        group.throughput(Throughput::Elements(smooth.len() as u64));
        group.bench_function(format!("warm_64_sequence_frames{suffix}"), |b| {
            b.iter(|| {
                solve.reset();
                smooth
                    .iter()
                    .enumerate()
                    .map(|(i, f)| solve.map(i as f64 / 30.0, f).weights.as_array()[19])
                    .sum::<f32>()
            })
        });
        group.finish();
    }
    let (lead_in, frames) = detected_sequence.split_at(30);
    detected_solve.calibrate(&lead_in.iter().map(|f| f.landmarks).collect::<Vec<_>>());
    let mut group = c.benchmark_group("solve");
    group.throughput(Throughput::Elements(frames.len() as u64));
    group.bench_function("warm_60_detected_sequence_frames_profile", |b| {
        b.iter(|| {
            detected_solve.reset();
            frames.iter().map(|f| detected_solve.map(f.t_s, &f.landmarks).weights.as_array()[19]).sum::<f32>()
        })
    });
    group.finish();
}

/// dlib's points on the renders of a 90-frame sequence (30 lead-in frames, then 60):
/// `yanimoji synth --frames 90 --seed 306 --identity random --out seq.jsonl`,
/// `yanimoji render --sequence seq.jsonl --out frames`, `yanimoji detect frames --out seed306.jsonl`.
fn detected_sequence() -> Vec<yanimoji::mapper::input::Frame> {
    let path = std::path::Path::new("tests/fixtures/detect/sequence/seed306.jsonl");
    let sequence = yanimoji::mapper::input::read(path, 30.0).expect("the detected sequence reads");
    assert_eq!(sequence.frames.len(), 90, "every frame had a face");
    sequence.frames
}

criterion_group!(benches, bench);
criterion_main!(benches);
