//! The same render on 1 and 2 threads and with odd tile sizes gives identical bytes.

use yanimoji::avatar::Material;
use yanimoji::output::png::{self, Tonemap};
use yanimoji::render::{framing, render, shapes, Integrator, Scene, Settings};

#[test]
fn threads_and_tile_sizes_do_not_change_a_byte() {
    let (topology, posed) = shapes::bumpy_sphere(4_000);
    let scene = Scene::build(
        &topology,
        &posed,
        &[Material { metallic: 0.0, roughness: 0.5, ..Material::default() }],
        &[],
    );
    let (lo, hi) = posed.bounds().unwrap();
    let camera = framing::front_camera(lo, hi, 37, 29);
    for integrator in [Integrator::Direct, Integrator::Path] {
        let base = Settings { integrator, samples_per_pixel: 5, seed: 11, ..Settings::default() };
        let variants = [(Some(1), 8), (Some(2), 8), (Some(2), 5), (Some(2), 13), (Some(1), 1)];
        let films: Vec<_> = variants
            .iter()
            .map(|&(threads, tile_px)| {
                render(&scene, &camera, &Settings { threads, tile_px, ..base.clone() }, &|_, _| {}).unwrap()
            })
            .collect();
        let bytes: Vec<Vec<u8>> =
            films.iter().map(|f| png::encode(f, Tonemap::Filmic, png::Channels::Rgb).unwrap()).collect();
        for (i, f) in films.iter().enumerate().skip(1) {
            let same = f
                .beauty
                .iter()
                .zip(&films[0].beauty)
                .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits));
            assert!(same, "{integrator:?} variant {:?} changed the beauty bits", variants[i]);
            assert_eq!(bytes[i], bytes[0], "{integrator:?} variant {:?} changed the PNG", variants[i]);
            assert_eq!(
                f.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
                films[0].depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>()
            );
        }
        let other_seed = render(&scene, &camera, &Settings { seed: 12, ..base.clone() }, &|_, _| {}).unwrap();
        assert_ne!(other_seed.beauty, films[0].beauty, "the seed matters");
        assert!(films[0].material_id.contains(&1) && films[0].material_id.contains(&0));
    }
}
