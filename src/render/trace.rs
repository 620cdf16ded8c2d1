//! The render loop: the image is cut into square tiles traced in parallel on a local rayon pool;
//! every pixel depends only on its own samples, so tiles and threads never change a byte.

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{Vec2, Vec3, Vec3A, Vec4};
use rayon::prelude::*;

use super::film::{Film, PixelAovs};
use super::sampling::PixelSampler;
use super::scene::Scene;
use super::settings::{Integrator, Settings};
use super::traverse::Ray;
use super::{integrator_direct, integrator_path};
use crate::camera::Camera;

/// Why a render could not start.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Zero samples per pixel, a zero tile size or an empty image.
    #[error("invalid render settings: {0}")]
    Settings(String),
    /// The worker pool could not be created.
    #[error("could not start {threads} render threads: {message}")]
    Threads {
        /// Requested thread count (0 = rayon's default).
        threads: usize,
        /// rayon's message.
        message: String,
    },
}

/// One finished tile: its top-left pixel and its pixels, row by row.
type TilePixels = (u32, u32, Vec<(Vec4, PixelAovs)>);

/// Renders `scene` through `camera`; `progress(done, total)` is called as tiles finish.
///
/// # Errors
/// Invalid settings (see [`RenderError`]) or a thread pool that cannot start.
pub fn render(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Film, RenderError> {
    if settings.samples_per_pixel == 0 {
        return Err(RenderError::Settings("samples per pixel must be at least 1".into()));
    }
    if settings.tile_px == 0 {
        return Err(RenderError::Settings("tile size must be at least 1 pixel".into()));
    }
    if camera.width_px == 0 || camera.height_px == 0 {
        return Err(RenderError::Settings(format!(
            "image size {}x{} is empty",
            camera.width_px, camera.height_px
        )));
    }
    let threads = settings.threads.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| RenderError::Threads { threads, message: e.to_string() })?;
    let tile = settings.tile_px;
    let (tiles_x, tiles_y) = (camera.width_px.div_ceil(tile), camera.height_px.div_ceil(tile));
    let total = tiles_x as usize * tiles_y as usize;
    let done = AtomicUsize::new(0);
    let tiles: Vec<TilePixels> = pool.install(|| {
        (0..total)
            .into_par_iter()
            .map(|t| {
                let (x0, y0) = ((t as u32 % tiles_x) * tile, (t as u32 / tiles_x) * tile);
                let x1 = (x0 + tile).min(camera.width_px);
                let y1 = (y0 + tile).min(camera.height_px);
                let pixels = render_tile(scene, camera, settings, Tile { lo: (x0, y0), hi: (x1, y1) });
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                (x0, y0, pixels)
            })
            .collect()
    });
    let mut film = Film::new(camera.width_px, camera.height_px);
    for (x0, y0, pixels) in tiles {
        let width = (x0 + tile).min(camera.width_px) - x0;
        for (i, (beauty, aovs)) in pixels.into_iter().enumerate() {
            film.set(x0 + i as u32 % width, y0 + i as u32 / width, beauty, aovs);
        }
    }
    Ok(film)
}

/// The self-intersection offset for rays leaving a surface, relative to the scene's size.
#[must_use]
pub fn ray_epsilon(scene: &Scene) -> f32 {
    let (lo, hi) = scene.bounds();
    1e-4 * (hi - lo).length().max(lo.abs().max(hi.abs()).max_element()).max(1e-3)
}

/// A rectangle of pixels, `lo` inclusive to `hi` exclusive.
#[derive(Clone, Copy, Debug)]
struct Tile {
    lo: (u32, u32),
    hi: (u32, u32),
}

/// The pixels of `tile`, row by row.
fn render_tile(scene: &Scene, camera: &Camera, settings: &Settings, tile: Tile) -> Vec<(Vec4, PixelAovs)> {
    let Tile { lo, hi } = tile;
    match settings.integrator {
        Integrator::Direct => render_tile_direct(scene, camera, settings, tile),
        Integrator::Path => (lo.1..hi.1)
            .flat_map(|y| (lo.0..hi.0).map(move |x| (x, y)))
            .map(|(x, y)| render_pixel_path(scene, camera, settings, x, y))
            .collect(),
    }
}

/// Edge of the pixel blocks whose camera rays are traced as one packet.
const BLOCK_PX: u32 = 4;

/// The tile's pixels block by block (4×4, row by row inside), so packets hold neighbours.
fn block_order(Tile { lo, hi }: Tile) -> Vec<(u32, u32)> {
    let mut order = Vec::with_capacity(((hi.0 - lo.0) * (hi.1 - lo.1)) as usize);
    for by in (lo.1..hi.1).step_by(BLOCK_PX as usize) {
        for bx in (lo.0..hi.0).step_by(BLOCK_PX as usize) {
            for y in by..(by + BLOCK_PX).min(hi.1) {
                for x in bx..(bx + BLOCK_PX).min(hi.0) {
                    order.push((x, y));
                }
            }
        }
    }
    order
}

fn pixel_sampler(settings: &Settings, camera: &Camera, x: u32, y: u32) -> PixelSampler {
    let pixel_index = u64::from(y) * u64::from(camera.width_px) + u64::from(x);
    PixelSampler::new(settings.seed, pixel_index, settings.samples_per_pixel)
}

/// The direct integrator over a tile: sample by sample, all its pixels' camera rays at once (see
/// [`integrator_direct::Batch`]); each pixel still sums its own samples in sample order.
fn render_tile_direct(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    tile: Tile,
) -> Vec<(Vec4, PixelAovs)> {
    let Tile { lo, hi } = tile;
    let order = block_order(tile);
    let samplers: Vec<PixelSampler> =
        order.iter().map(|&(x, y)| pixel_sampler(settings, camera, x, y)).collect();
    let epsilon = ray_epsilon(scene);
    let mut batch = integrator_direct::Batch::default();
    let (mut rays, mut draws, mut radiance) = (Vec::new(), Vec::new(), Vec::new());
    let mut sums = vec![Vec4::ZERO; order.len()];
    for s in 0..settings.samples_per_pixel {
        rays.clear();
        draws.clear();
        for (&(x, y), sampler) in order.iter().zip(&samplers) {
            let corner = Vec2::new(x as f32, y as f32);
            let (origin, direction) = camera.ray_through(corner + sampler.get_2d(s, 0));
            rays.push(Ray::new(origin, direction, 0.0, f32::INFINITY));
            draws.push(integrator_direct::SampleDraws {
                sky: sampler.get_2d(s, 1),
                lobe: sampler.get_1d(s, 5),
            });
        }
        batch.radiance(scene, settings, &rays, &draws, epsilon, &mut radiance);
        for ((sum, ray), l) in sums.iter_mut().zip(&rays).zip(&radiance) {
            *sum += sample_rgba(settings, *l, ray.direction);
        }
    }
    let width = hi.0 - lo.0;
    let mut pixels = vec![(Vec4::ZERO, PixelAovs::BACKGROUND); order.len()];
    let spp = settings.samples_per_pixel as f32;
    for (&(x, y), sum) in order.iter().zip(sums) {
        let centre = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
        pixels[((y - lo.1) * width + (x - lo.0)) as usize] = (sum / spp, centre_aovs(scene, camera, centre));
    }
    pixels
}

/// One sample's contribution to its pixel: radiance and alpha 1 on a hit, the background
/// otherwise.
fn sample_rgba(settings: &Settings, radiance: Option<Vec3>, direction: Vec3A) -> Vec4 {
    match radiance {
        // A non-finite sample (a degenerate triangle's NaN normal) is dropped, not spread.
        Some(l) if l.is_finite() => l.extend(1.0),
        Some(_) => Vec4::W,
        None if settings.transparent => Vec4::ZERO,
        None => settings.environment.radiance(direction).extend(1.0),
    }
}

/// All path-traced samples of one pixel, summed in sample order, plus the AOVs at its centre.
fn render_pixel_path(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    x: u32,
    y: u32,
) -> (Vec4, PixelAovs) {
    let sampler = pixel_sampler(settings, camera, x, y);
    let epsilon = ray_epsilon(scene);
    let corner = Vec2::new(x as f32, y as f32);
    let mut sum = Vec4::ZERO;
    for s in 0..settings.samples_per_pixel {
        let (origin, direction) = camera.ray_through(corner + sampler.get_2d(s, 0));
        let ray = Ray::new(origin, direction, 0.0, f32::INFINITY);
        let radiance = integrator_path::radiance(scene, settings, &ray, &sampler, s, epsilon);
        sum += sample_rgba(settings, radiance, direction);
    }
    (sum / settings.samples_per_pixel as f32, centre_aovs(scene, camera, corner + Vec2::splat(0.5)))
}

fn centre_aovs(scene: &Scene, camera: &Camera, pixel: Vec2) -> PixelAovs {
    let (origin, direction) = camera.ray_through(pixel);
    let ray = Ray::new(origin, direction, 0.0, f32::INFINITY);
    let Some(hit) = scene.intersect(&ray) else { return PixelAovs::BACKGROUND };
    let point = scene.surface(&ray, &hit);
    let forward = -camera.world_from_camera.matrix3.z_axis;
    PixelAovs {
        depth: hit.t * direction.dot(forward),
        normal: Vec3::from(point.shading_normal),
        albedo: point.material.base_color,
        material_id: point.material_index + 1,
    }
}
