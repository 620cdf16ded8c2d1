//! EXR output: every channel written is read back with the `exr` crate, with the right values.

use ::exr::prelude::{ReadChannels, ReadLayers};
use glam::Vec3;
use yanimoji::avatar::Material;
use yanimoji::camera::Camera;
use yanimoji::output::exr::{self, ExrPrecision};
use yanimoji::render::{render, shapes, Scene, Settings};

#[test]
fn every_layer_reads_back() {
    let (topology, posed) = shapes::plane(Vec3::ZERO, 1.0, 1);
    let scene = Scene::build(&topology, &posed, &[Material { metallic: 0.0, ..Material::default() }], &[]);
    // The plane covers the centre of the view; the corners see background.
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 1.5), Vec3::ZERO, Vec3::Y, 50.0, 20, 16);
    let film = render(&scene, &camera, &Settings { samples_per_pixel: 2, ..Settings::default() }, &|_, _| {})
        .unwrap();
    let dir = tempfile::Builder::new()
        .prefix(&format!("yanimoji-render-exr-{}-", std::process::id()))
        .tempdir()
        .unwrap();
    for precision in [ExrPrecision::Half, ExrPrecision::Float] {
        let path = dir.path().join(format!("{precision:?}.exr"));
        exr::write(&path, &film, precision).unwrap();
        let image = ::exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .from_file(&path)
            .unwrap();
        assert_eq!(image.layer_data.len(), 1);
        let layer = &image.layer_data[0];
        assert_eq!((layer.size.0, layer.size.1), (20, 16));
        let names: Vec<String> = layer.channel_data.list.iter().map(|c| c.name.to_string()).collect();
        let expected =
            ["A", "B", "G", "N.X", "N.Y", "N.Z", "R", "Z", "albedo.B", "albedo.G", "albedo.R", "id"];
        assert_eq!(names, expected);
        let channel = |name: &str| {
            let c = layer.channel_data.list.iter().find(|c| c.name.to_string() == name).unwrap();
            c.sample_data.values_as_f32().collect::<Vec<f32>>()
        };
        let tolerance = if precision == ExrPrecision::Half { 2e-3 } else { 0.0 };
        let centre = film.index(10, 8);
        let r = channel("R");
        for (i, p) in film.beauty.iter().enumerate() {
            assert!((r[i] - p.x).abs() <= tolerance * p.x.abs().max(1.0), "R at {i}");
        }
        assert_eq!(channel("Z")[centre], film.depth[centre], "depth is always f32, lossless");
        assert!((film.depth[centre] - 1.5).abs() < 1e-5);
        assert_eq!(channel("Z")[0], f32::INFINITY, "background depth");
        assert_eq!(channel("N.Z")[centre], 1.0);
        assert_eq!(channel("N.X")[centre], 0.0);
        assert_eq!(channel("albedo.G")[centre], 1.0);
        assert_eq!(channel("id")[centre], 1.0);
        assert_eq!(channel("id")[0], 0.0);
        assert_eq!(channel("A")[centre], 1.0);
        let is_half = matches!(
            layer.channel_data.list.iter().find(|c| c.name.to_string() == "R").unwrap().sample_data,
            ::exr::prelude::FlatSamples::F16(_)
        );
        assert_eq!(is_half, precision == ExrPrecision::Half);
    }
    assert!(exr::write(&dir.path().join("missing/x.exr"), &film, ExrPrecision::Half).is_err());
}
