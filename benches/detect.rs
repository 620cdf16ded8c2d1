//! Speed of the detector on one thread, against dlib's (Python module, 1 thread, 640×480 render,
//! `shared/reference/dlib.md`): model load 1.25 s, detection 28.6 ms (upsample 0) and 124 ms
//! (upsample 1), prediction 1.37 ms per face. Targets: load ≤ 0.8 s, detection ≤ 20 ms without
//! upsampling, prediction ≤ 0.3 ms. `predict_68_box_jitter_1` is the command line's default
//! prediction (`--box-jitter 1`: 54 predictions and a mirrored grey image per face).
//!
//! Needs dlib's 68-point model (Debian's libdlib-data, or `YANIMOJI_DLIB_MODEL`).

use std::path::Path;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use yanimoji::detect::{self, BoxJitter, FaceDetector, GreyImage};

fn bench(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("one thread");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/detect/render_00_neutral.png");
    let picture = image::open(&fixture).expect("fixture render").to_rgb8();
    let model = detect::locate_model(None).unwrap_or_else(|e| panic!("{e}"));
    let predictor = detect::load_predictor(&model).unwrap_or_else(|e| panic!("{e}"));
    let faces = FaceDetector::frontal();
    let face = faces.detect(&picture, 1)[0].face;
    let grey = GreyImage::from_rgb(&picture);

    let mut group = c.benchmark_group("detect");
    group.sample_size(10).measurement_time(Duration::from_secs(15));
    group.bench_function("model_load", |b| b.iter(|| detect::load_predictor(&model).expect("loads")));
    group.finish();

    let mut group = c.benchmark_group("detect");
    group.sample_size(20);
    for upsample in [0, 1] {
        group.bench_function(format!("faces_640x480_upsample_{upsample}"), |b| {
            pool.install(|| b.iter(|| faces.detect(&picture, upsample)))
        });
    }
    group.bench_function("predict_68", |b| pool.install(|| b.iter(|| predictor.predict(&grey, face))));
    group.bench_function("predict_68_box_jitter_1", |b| {
        pool.install(|| b.iter(|| BoxJitter::STABLE.predict(&predictor, &grey, face)))
    });
    group.bench_function("grey_640x480", |b| b.iter(|| GreyImage::from_rgb(&picture)));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
