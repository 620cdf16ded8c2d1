//! Known-answer renders: a Lambertian plane (ρE/π), a glTF dielectric at normal incidence (the
//! closed-form BRDF), the white furnace (radiance 1), and the depth/normal AOVs of a plane.

use std::f32::consts::PI;

use glam::{Vec3, Vec4};
use yanimoji::avatar::Material;
use yanimoji::camera::Camera;
use yanimoji::render::{
    render, shapes, DirectionalLight, Environment, Integrator, Scene, Settings, ShadingModel,
};

fn grey(albedo: f32, metallic: f32, roughness: f32) -> Material {
    Material {
        base_color_factor: Vec4::new(albedo, albedo, albedo, 1.0),
        metallic,
        roughness,
        ..Material::default()
    }
}

fn one_light(irradiance: f32) -> Settings {
    Settings {
        lights: vec![DirectionalLight::new(Vec3::Z, irradiance)],
        environment: Environment::Constant(Vec3::ZERO),
        samples_per_pixel: 4,
        ..Settings::default()
    }
}

fn front_camera(distance: f32, fov_deg: f32, size: u32) -> Camera {
    Camera::look_at(Vec3::new(0.0, 0.0, distance), Vec3::ZERO, Vec3::Y, fov_deg, size, size)
}

#[test]
fn lambertian_plane_facing_the_light_has_radiance_rho_e_over_pi() {
    let (topology, posed) = shapes::plane(Vec3::ZERO, 2.0, 4);
    let (rho, irradiance) = (0.6, 2.5);
    let mut scene = Scene::build(&topology, &posed, &[grey(rho, 0.0, 1.0)], &[]);
    scene.set_shading_model(0, ShadingModel::Lambert);
    let film = render(&scene, &front_camera(3.0, 20.0, 32), &one_light(irradiance), &|_, _| {}).unwrap();
    let expected = rho * irradiance / PI;
    for (i, p) in film.beauty.iter().enumerate() {
        for c in 0..3 {
            assert!(
                (p[c] - expected).abs() <= 0.01 * expected,
                "pixel {i} channel {c}: {} vs {expected}",
                p[c]
            );
        }
        assert_eq!(p.w, 1.0);
    }
}

#[test]
fn gltf_dielectric_of_roughness_one_matches_the_closed_form_at_normal_incidence() {
    // glTF appendix B with V = L = N: F = 0.04, D = 1/(πα²) = 1/π, V = 1/4, so
    // f = (1 − 0.04)ρ/π + 0.04 · (1/π) · (1/4) and L = f · E.
    let (topology, posed) = shapes::plane(Vec3::ZERO, 2.0, 1);
    let (rho, irradiance) = (0.5, 3.0);
    let scene = Scene::build(&topology, &posed, &[grey(rho, 0.0, 1.0)], &[]);
    // A 2° field of view keeps every view direction within 1° of the normal.
    let film = render(&scene, &front_camera(20.0, 2.0, 16), &one_light(irradiance), &|_, _| {}).unwrap();
    let expected = irradiance * (0.96 * rho + 0.01) / PI;
    let lambert_only = irradiance * rho / PI;
    assert!((expected - lambert_only).abs() > 0.02 * expected, "the test can tell the lobes apart");
    for p in &film.beauty {
        assert!((p.x - expected).abs() <= 0.01 * expected, "{} vs {expected}", p.x);
    }
}

#[test]
fn white_furnace_path_traced_sphere_has_radiance_one() {
    let (topology, posed) = shapes::sphere(Vec3::ZERO, 1.0, 48, 96);
    let mut scene = Scene::build(&topology, &posed, &[grey(1.0, 0.0, 1.0)], &[]);
    scene.set_shading_model(0, ShadingModel::Lambert);
    let settings = Settings {
        integrator: Integrator::Path,
        lights: Vec::new(),
        environment: Environment::Constant(Vec3::ONE),
        samples_per_pixel: 16,
        ..Settings::default()
    };
    let film = render(&scene, &front_camera(4.0, 35.0, 48), &settings, &|_, _| {}).unwrap();
    let on_sphere: Vec<f32> =
        film.beauty.iter().zip(&film.material_id).filter(|(_, &id)| id == 1).map(|(p, _)| p.x).collect();
    assert!(on_sphere.len() > 48 * 48 / 4, "the sphere covers the image centre: {}", on_sphere.len());
    let mean = on_sphere.iter().sum::<f32>() / on_sphere.len() as f32;
    assert!((mean - 1.0).abs() < 0.02, "mean furnace radiance {mean}");
    let within = on_sphere.iter().filter(|&&v| (v - 1.0).abs() < 0.02).count();
    assert!(
        within as f32 > 0.95 * on_sphere.len() as f32,
        "{within} of {} pixels within 2 %",
        on_sphere.len()
    );
}

#[test]
fn depth_and_normal_aovs_of_a_plane_are_exact() {
    let (topology, posed) = shapes::plane(Vec3::ZERO, 4.0, 2);
    let scene = Scene::build(&topology, &posed, &[grey(0.5, 0.0, 0.5)], &[]);
    // Off-axis eye, still looking straight down −Z: z-depth is 2 everywhere.
    let camera = Camera::look_at(Vec3::new(0.3, -0.2, 2.0), Vec3::new(0.3, -0.2, 0.0), Vec3::Y, 40.0, 24, 20);
    let film = render(&scene, &camera, &one_light(1.0), &|_, _| {}).unwrap();
    for i in 0..film.depth.len() {
        assert!((film.depth[i] - 2.0).abs() < 1e-4, "depth {} at {i}", film.depth[i]);
        assert!((film.normal[i] - Vec3::Z).length() < 1e-5, "normal {} at {i}", film.normal[i]);
        assert!((film.albedo[i] - Vec3::splat(0.5)).length() < 1e-6);
        assert_eq!(film.material_id[i], 1);
    }
    // A camera looking past the plane sees background: infinite depth, id 0.
    let away = Camera::look_at(Vec3::new(0.0, 0.0, 2.0), Vec3::new(0.0, 0.0, 4.0), Vec3::Y, 40.0, 8, 8);
    let film = render(&scene, &away, &one_light(1.0), &|_, _| {}).unwrap();
    assert!(film.depth.iter().all(|d| d.is_infinite()) && film.material_id.iter().all(|&id| id == 0));
}
