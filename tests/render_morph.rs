//! A morph target at weight 1 renders exactly like a mesh built with the displaced positions.

mod render_support;

use glam::Vec3;
use yanimoji::avatar::{self, MorphWeights};
use yanimoji::camera::Camera;
use yanimoji::render::{render, Scene, Settings};
use yanimoji::{Blendshape, Weights};

#[test]
fn weight_one_equals_the_displaced_mesh() {
    let dir = render_support::temp_dir("morph");
    let (morphing, baked) = (dir.path().join("morphing.glb"), dir.path().join("baked.glb"));
    render_support::write_quad_glb(&morphing, render_support::QUAD, Some((render_support::DELTA, "JawOpen")));
    render_support::write_quad_glb(&baked, render_support::displaced_quad(), None);
    let camera = Camera::look_at(Vec3::new(0.3, 0.2, 2.5), Vec3::ZERO, Vec3::Y, 35.0, 40, 32);
    let settings = Settings { samples_per_pixel: 4, ..Settings::default() };
    let film_of = |path: &std::path::Path, weights: &MorphWeights| {
        let avatar = avatar::load(path).unwrap();
        let posed = avatar.morph(weights);
        let scene = Scene::build(avatar.topology(), &posed, avatar.materials(), avatar.textures());
        render(&scene, &camera, &settings, &|_, _| {}).unwrap()
    };
    let reference = film_of(&baked, &MorphWeights::default());
    let by_name = film_of(&morphing, &Weights::NEUTRAL.with(Blendshape::JawOpen, 1.0).into());
    let by_index = film_of(&morphing, &MorphWeights { by_index: vec![(0, 1.0)], ..MorphWeights::default() });
    let neutral = film_of(&morphing, &MorphWeights::default());
    assert_eq!(by_name.beauty, reference.beauty, "weight 1 by name");
    assert_eq!(by_name.depth, reference.depth);
    assert_eq!(by_index.beauty, reference.beauty, "weight 1 by index");
    assert_ne!(neutral.beauty, reference.beauty, "the morph is visible");
}
