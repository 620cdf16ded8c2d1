//! An unbiased path tracer: BRDF-sampled bounces that collect the environment when they escape,
//! next-event estimation of the directional lights (delta lights are reachable only that way, so
//! nothing is counted twice), Russian roulette after three bounces.

use glam::Vec3;

use super::integrator_direct::{light_sum, shading_frame, spawn_ray};
use super::sampling::PixelSampler;
use super::scene::Scene;
use super::settings::Settings;
use super::traverse::Ray;

/// One sample of radiance along a camera ray; `None` when the camera ray itself escapes.
#[must_use]
pub fn radiance(
    scene: &Scene,
    settings: &Settings,
    camera_ray: &Ray,
    sampler: &PixelSampler,
    sample: u32,
    epsilon: f32,
) -> Option<Vec3> {
    let mut ray = *camera_ray;
    let mut throughput = Vec3::ONE;
    let mut sum = Vec3::ZERO;
    for bounce in 0..=settings.max_bounces {
        let Some(hit) = scene.intersect(&ray) else {
            if bounce == 0 {
                return None;
            }
            sum += throughput * settings.environment.radiance(ray.direction.normalize());
            break;
        };
        let point = scene.surface(&ray, &hit);
        let (frame, v) = shading_frame(&point, -ray.direction.normalize());
        sum += throughput * light_sum(scene, settings, &point, &frame, v, epsilon);
        if bounce == settings.max_bounces {
            break;
        }
        // Stratified dimensions for the first bounce, plain hashes deeper down.
        let dim = 16 + 4 * bounce;
        let (u, lobe) = if bounce == 0 {
            (sampler.get_2d(sample, 2), sampler.get_1d(sample, dim))
        } else {
            let u = glam::Vec2::new(sampler.get_1d(sample, dim + 1), sampler.get_1d(sample, dim + 2));
            (u, sampler.get_1d(sample, dim))
        };
        let Some(l) = point.material.sample(v, u, lobe) else { break };
        let l_world = frame.to_world(l);
        if l_world.dot(point.geometric_normal) <= 0.0 {
            break;
        }
        let pdf = point.material.pdf(v, l);
        if pdf <= 0.0 {
            break;
        }
        throughput *= point.material.eval(v, l) * (l.z / pdf);
        if bounce >= 3 {
            let survive = throughput.max_element().min(0.95);
            if sampler.get_1d(sample, dim + 3) >= survive {
                break;
            }
            throughput /= survive;
        }
        ray = spawn_ray(&point, l_world, epsilon, f32::INFINITY);
    }
    Some(sum)
}
