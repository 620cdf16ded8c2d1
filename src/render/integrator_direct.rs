//! Direct lighting: each directional light through a shadow ray, plus the environment through one
//! BRDF-sampled ambient-occlusion ray per sample whose range is a fraction of the scene size.

use glam::{Vec2, Vec3, Vec3A};

use super::brdf::Frame;
use super::scene::{Scene, SurfacePoint};
use super::settings::Settings;
use super::traverse::Ray;

/// The local frame at a hit and the outgoing direction in it. A shading normal facing away from
/// the viewer (silhouettes of smooth meshes) falls back to the geometric normal.
pub(crate) fn shading_frame(point: &SurfacePoint, towards_viewer: Vec3A) -> (Frame, Vec3A) {
    let frame = Frame::new(point.shading_normal);
    let v = frame.to_local(towards_viewer);
    if v.z > 1e-4 {
        return (frame, v);
    }
    let frame = Frame::new(point.geometric_normal);
    let v = frame.to_local(towards_viewer);
    (frame, Vec3A::new(v.x, v.y, v.z.max(1e-4)).normalize())
}

/// A ray leaving `point` along `direction` (on the geometric normal's side), offset against
/// self-intersection by `epsilon`.
pub(crate) fn spawn_ray(point: &SurfacePoint, direction: Vec3A, epsilon: f32, tmax: f32) -> Ray {
    Ray::new(point.position + point.geometric_normal * epsilon, direction, 0.0, tmax)
}

/// Radiance reflected at `point` towards `towards_viewer` from every directional light (with
/// shadow rays).
pub(crate) fn light_sum(
    scene: &Scene,
    settings: &Settings,
    point: &SurfacePoint,
    frame: &Frame,
    v: Vec3A,
    epsilon: f32,
) -> Vec3 {
    let mut sum = Vec3::ZERO;
    for light in &settings.lights {
        let l_world = light.direction_to_light;
        if l_world.dot(point.geometric_normal) <= 0.0 {
            continue;
        }
        let l = frame.to_local(l_world);
        let f = point.material.eval(v, l);
        if f == Vec3::ZERO {
            continue;
        }
        if !scene.occluded(&spawn_ray(point, l_world, epsilon, f32::INFINITY)) {
            sum += f * light.irradiance * l.z;
        }
    }
    sum
}

/// One sample of radiance along a camera ray; `None` when it escapes (background).
#[must_use]
pub fn radiance(
    scene: &Scene,
    settings: &Settings,
    ray: &Ray,
    sky_sample: Vec2,
    lobe_choice: f32,
    epsilon: f32,
) -> Option<Vec3> {
    let hit = scene.intersect(ray)?;
    let point = scene.surface(ray, &hit);
    let towards_viewer = -ray.direction.normalize();
    let (frame, v) = shading_frame(&point, towards_viewer);
    let mut sum = light_sum(scene, settings, &point, &frame, v, epsilon);
    // The sky through one BRDF-sampled ray: cosine sampling made glossy highlights sparkle.
    if let Some(l) = point.material.sample(v, sky_sample, lobe_choice) {
        let l_world = frame.to_world(l);
        let pdf = point.material.pdf(v, l);
        if l_world.dot(point.geometric_normal) > 0.0 && pdf > 0.0 {
            let (lo, hi) = scene.bounds();
            let ao_range = settings.ao_distance_fraction * (hi - lo).length();
            if !scene.occluded(&spawn_ray(&point, l_world, epsilon, ao_range)) {
                sum += point.material.eval(v, l) * settings.environment.radiance(l_world) * (l.z / pdf);
            }
        }
    }
    Some(sum)
}
