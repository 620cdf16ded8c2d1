//! Direct lighting: each directional light through a shadow ray, plus the environment through one
//! BRDF-sampled ambient-occlusion ray per sample whose range is a fraction of the scene size.

use glam::{Vec2, Vec3, Vec3A};

use super::brdf::Frame;
use super::lights::DirectionalLight;
use super::scene::{Scene, SurfacePoint};
use super::settings::Settings;
use super::traverse::{Hit, Ray};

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

/// One sample of radiance along each camera ray of a batch (a tile's pixels, neighbours next to
/// each other): camera rays and each light's shadow rays are traced in packets, the
/// ambient-occlusion rays (scattered directions) one by one. Per ray the arithmetic and its
/// order are those of a lone ray, so batching never changes a pixel.
#[derive(Debug, Default)]
pub struct Batch {
    hits: Vec<Option<Hit>>,
    shading: Vec<Option<(SurfacePoint, Frame, Vec3A)>>,
    sums: Vec<Vec3>,
    shadow_rays: Vec<Ray>,
    shadow_terms: Vec<(usize, Vec3)>,
    blocked: Vec<bool>,
}

/// The random numbers one camera sample of the direct integrator uses at its hit.
#[derive(Clone, Copy, Debug)]
pub struct SampleDraws {
    /// Chooses the sky direction.
    pub sky: Vec2,
    /// Chooses the BRDF lobe for it.
    pub lobe: f32,
}

impl Batch {
    /// Radiance along each of `rays` (`None` where it escapes), `draws[i]` belonging to `rays[i]`.
    pub fn radiance(
        &mut self,
        scene: &Scene,
        settings: &Settings,
        rays: &[Ray],
        draws: &[SampleDraws],
        epsilon: f32,
        out: &mut Vec<Option<Vec3>>,
    ) {
        let n = rays.len();
        self.hits.resize(n, None);
        scene.intersect_many(rays, &mut self.hits);
        self.shading.clear();
        self.shading.extend(rays.iter().zip(&self.hits).map(|(ray, hit)| {
            let point = scene.surface(ray, hit.as_ref()?);
            let (frame, v) = shading_frame(&point, -ray.direction.normalize());
            Some((point, frame, v))
        }));
        self.sums.clear();
        self.sums.resize(n, Vec3::ZERO);
        for light in &settings.lights {
            self.light_pass(scene, light, epsilon);
        }
        let (lo, hi) = scene.bounds();
        let ao_range = settings.ao_distance_fraction * (hi - lo).length();
        out.clear();
        out.extend(self.shading.iter().zip(&self.sums).zip(draws).map(|((shading, &sum), draw)| {
            let (point, frame, v) = shading.as_ref()?;
            Some(sum + sky_term(scene, settings, point, frame, *v, *draw, epsilon, ao_range))
        }));
    }

    /// Adds one light's contribution to every hit that faces it and sees it.
    fn light_pass(&mut self, scene: &Scene, light: &DirectionalLight, epsilon: f32) {
        self.shadow_rays.clear();
        self.shadow_terms.clear();
        let l_world = light.direction_to_light;
        for (i, shading) in self.shading.iter().enumerate() {
            let Some((point, frame, v)) = shading else { continue };
            if l_world.dot(point.geometric_normal) <= 0.0 {
                continue;
            }
            let l = frame.to_local(l_world);
            let f = point.material.eval(*v, l);
            if f == Vec3::ZERO {
                continue;
            }
            self.shadow_rays.push(spawn_ray(point, l_world, epsilon, f32::INFINITY));
            self.shadow_terms.push((i, f * light.irradiance * l.z));
        }
        self.blocked.resize(self.shadow_rays.len(), false);
        scene.occluded_many(&self.shadow_rays, &mut self.blocked);
        for (&(i, term), &blocked) in self.shadow_terms.iter().zip(&self.blocked) {
            if !blocked {
                self.sums[i] += term;
            }
        }
    }
}

/// The sky through one BRDF-sampled ray: cosine sampling made glossy highlights sparkle.
#[allow(clippy::too_many_arguments)]
fn sky_term(
    scene: &Scene,
    settings: &Settings,
    point: &SurfacePoint,
    frame: &Frame,
    v: Vec3A,
    draw: SampleDraws,
    epsilon: f32,
    ao_range: f32,
) -> Vec3 {
    let Some(l) = point.material.sample(v, draw.sky, draw.lobe) else { return Vec3::ZERO };
    let l_world = frame.to_world(l);
    let pdf = point.material.pdf(v, l);
    if l_world.dot(point.geometric_normal) <= 0.0 || pdf <= 0.0 {
        return Vec3::ZERO;
    }
    if scene.occluded(&spawn_ray(point, l_world, epsilon, ao_range)) {
        return Vec3::ZERO;
    }
    point.material.eval(v, l) * settings.environment.radiance(l_world) * (l.z / pdf)
}
