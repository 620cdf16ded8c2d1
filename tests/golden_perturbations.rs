//! The tester is tested: deliberate perturbations of real renders must get the verdicts below
//! under the default tolerance, and the left/right winks must differ in the right direction.
//!
//! | perturbation                          | verdict          |
//! |---------------------------------------|------------------|
//! | none (re-render)                      | identical        |
//! | one channel of one pixel off by 1     | within tolerance |
//! | +1 % exposure (linear, re-encoded)    | different        |
//! | one-pixel shift                       | different        |
//! | missing morph target (weights ignored)| different        |
//! | a NaN pixel (EXR)                     | different        |

mod common;

use std::path::Path;

use glam::Vec4;
use yanimoji::compare::{compare, Raster, Tolerance, Verdict};
use yanimoji::golden::{cases, Case, Manifest};
use yanimoji::output::png;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn case(name: &str) -> Case {
    let manifest = Manifest::read(&root().join("golden/manifest.toml")).unwrap();
    manifest.cases.into_iter().find(|c| c.name == name).unwrap()
}

fn render(case: &Case, dir: &Path) -> Raster {
    let out = dir.join(format!("{}.{}", case.name, case.output.extension()));
    cases::produce(case, root(), &out).unwrap();
    Raster::read(&out).unwrap()
}

fn verdict(expected: &Raster, actual: &Raster) -> Verdict {
    compare(expected, actual, &Tolerance::default()).verdict()
}

#[test]
fn perturbations_get_the_expected_verdicts() {
    let dir = common::temp_dir("perturb");
    let neutral = case("neutral_front");
    let golden = Raster::read(&neutral.golden_path(&root().join("golden"))).unwrap();
    let fresh = render(&neutral, dir.path());
    assert_eq!(verdict(&golden, &fresh), Verdict::Identical);

    let mut one_level = golden.clone();
    let green = &mut one_level.channels.iter_mut().find(|(n, _)| n == "G").unwrap().1;
    let centre = 64 * 128 + 64;
    green[centre] =
        if green[centre] < 0.5 { green[centre] + 1.0 / 255.0 } else { green[centre] - 1.0 / 255.0 };
    assert_eq!(verdict(&golden, &one_level), Verdict::WithinTolerance);

    // +1 % exposure: decode the sRGB golden to linear, scale, encode again.
    let rgba = golden.to_rgba8();
    let brighter: Vec<u8> = rgba
        .chunks(4)
        .flat_map(|p| {
            let lin = |c: u8| {
                let s = f32::from(c) / 255.0;
                if s <= 0.04045 {
                    s / 12.92
                } else {
                    ((s + 0.055) / 1.055).powf(2.4)
                }
            };
            let v = Vec4::new(lin(p[0]) * 1.01, lin(p[1]) * 1.01, lin(p[2]) * 1.01, 1.0);
            png::encode_pixel(v, png::Tonemap::None)
        })
        .collect();
    assert_eq!(verdict(&golden, &Raster::from_rgba8(128, 128, &brighter)), Verdict::Different);

    let mut shifted = golden.clone();
    for (_, values) in &mut shifted.channels {
        let copy = values.clone();
        for y in 0..128 {
            for x in 1..128 {
                values[y * 128 + x] = copy[y * 128 + x - 1];
            }
        }
    }
    assert_eq!(verdict(&golden, &shifted), Verdict::Different);

    // A missing morph target: the smile case rendered as if its weights were ignored.
    let smile = case("preset_smile");
    let smile_golden = Raster::read(&smile.golden_path(&root().join("golden"))).unwrap();
    let ignored = Case { preset: None, weights: None, ..smile.clone() };
    assert_eq!(verdict(&smile_golden, &render(&ignored, dir.path())), Verdict::Different);

    // A NaN pixel in the EXR case's beauty.
    let exr = case("aov_layers_jaw_open");
    let exr_golden = Raster::read(&exr.golden_path(&root().join("golden"))).unwrap();
    let mut nan = render(&exr, dir.path());
    assert_eq!(verdict(&exr_golden, &nan), Verdict::Identical);
    nan.channels.iter_mut().find(|(n, _)| n == "R").unwrap().1[100] = f32::NAN;
    assert_eq!(verdict(&exr_golden, &nan), Verdict::Different);
}

#[test]
fn the_exr_golden_holds_the_aov_layers() {
    let exr = case("aov_layers_jaw_open");
    let golden = Raster::read(&exr.golden_path(&root().join("golden"))).unwrap();
    let names: Vec<&str> = golden.channels.iter().map(|(n, _)| n.as_str()).collect();
    for wanted in ["R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "albedo.R", "albedo.G", "albedo.B"] {
        assert!(names.contains(&wanted), "{wanted} missing from {names:?}");
    }
    assert!(names.iter().any(|n| n.contains("id")), "an object/material id channel: {names:?}");
    // Depth is finite on the face and infinite on the background.
    let z = golden.channel("Z").unwrap();
    let centre = z[32 * 64 + 32];
    assert!(centre.is_finite() && centre > 0.0, "{centre}");
    assert!(z[0].is_infinite(), "corner is background");
}

/// In an unmirrored image the subject's left eye is image-right: `wink_left` must change the
/// image-right eye (42–47, located with the generator's landmarks through the tiles' camera) and
/// leave the image-left eye (36–41) nearly as in the neutral golden; `wink_right` the other way.
#[test]
fn the_winks_differ_in_the_right_direction() {
    use yanimoji::avatar::MorphWeights;
    use yanimoji::face::{Generator, Identity};
    use yanimoji::pose::HeadPose;
    use yanimoji::render::Settings;
    use yanimoji::sheet::TileRenderer;

    let dir = root().join("golden");
    let neutral_case = case("neutral_front");
    let avatar = yanimoji::avatar::load(&root().join(&neutral_case.avatar)).unwrap();
    let generator = Generator::from_avatar(&avatar).unwrap();
    let [w, h] = neutral_case.size;
    let tiles = TileRenderer::new(&avatar, Some(&generator), w, h, Settings::default());
    let points = tiles.landmarks(&MorphWeights::default(), &HeadPose::FRONTAL, &Identity::NEUTRAL).unwrap();
    let eye_box = |range: std::ops::Range<usize>| {
        let (lo, hi) =
            points[range].iter().fold((glam::Vec2::MAX, glam::Vec2::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
        (lo - glam::Vec2::splat(2.0), hi + glam::Vec2::splat(2.0))
    };
    let (image_left_eye, image_right_eye) = (eye_box(36..42), eye_box(42..48));
    let neutral = Raster::read(&neutral_case.golden_path(&dir)).unwrap();
    let change = |r: &Raster, (lo, hi): (glam::Vec2, glam::Vec2)| {
        let mut sum = 0.0;
        for y in lo.y.max(0.0) as usize..=(hi.y as usize).min(r.height - 1) {
            for x in lo.x.max(0.0) as usize..=(hi.x as usize).min(r.width - 1) {
                for c in ["R", "G", "B"] {
                    sum += (r.channel(c).unwrap()[y * r.width + x]
                        - neutral.channel(c).unwrap()[y * r.width + x])
                        .abs();
                }
            }
        }
        sum
    };
    let left = Raster::read(&case("preset_wink_left").golden_path(&dir)).unwrap();
    let right = Raster::read(&case("preset_wink_right").golden_path(&dir)).unwrap();
    let (l_closed, l_open) = (change(&left, image_right_eye), change(&left, image_left_eye));
    let (r_closed, r_open) = (change(&right, image_left_eye), change(&right, image_right_eye));
    assert!(
        l_closed > 5.0 * l_open.max(0.1),
        "wink_left changes the image-right eye: {l_closed} vs {l_open}"
    );
    assert!(
        r_closed > 5.0 * r_open.max(0.1),
        "wink_right changes the image-left eye: {r_closed} vs {r_open}"
    );
}
