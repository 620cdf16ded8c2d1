//! What to render and how: integrator, samples, lights, environment, seed, threads, tiles.

use super::lights::{default_lights, DirectionalLight, Environment};

/// Which light transport to compute (`--integrator` and the golden manifest's `integrator`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum Integrator {
    /// Direct lighting: every directional light with a shadow ray, plus the environment through
    /// one ambient-occlusion ray per sample (no interreflection).
    #[default]
    Direct,
    /// An unbiased path tracer with next-event estimation of the directional lights.
    Path,
}

/// Everything the tracer needs besides the scene and the camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Samples per pixel (≥ 1).
    pub samples_per_pixel: u32,
    /// Light transport.
    pub integrator: Integrator,
    /// The directional lights.
    pub lights: Vec<DirectionalLight>,
    /// Radiance of rays that escape: lights the scene and fills the background.
    pub environment: Environment,
    /// Background pixels get alpha 0 and RGB 0 (the environment still lights the scene).
    pub transparent: bool,
    /// Maximum path length for [`Integrator::Path`] (bounces after the camera ray).
    pub max_bounces: u32,
    /// Occluders further than this fraction of the scene's bounding diagonal do not shadow the
    /// sky in [`Integrator::Direct`] (ambient occlusion range).
    pub ao_distance_fraction: f32,
    /// Seed of every random number.
    pub seed: u64,
    /// Worker threads; `None` lets rayon decide (`RAYON_NUM_THREADS`, else the core count).
    pub threads: Option<usize>,
    /// Square tile edge in pixels; any value gives the same image.
    pub tile_px: u32,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            samples_per_pixel: 16,
            integrator: Integrator::Direct,
            lights: default_lights(),
            environment: Environment::DEFAULT_SKY,
            transparent: false,
            max_bounces: 8,
            ao_distance_fraction: 0.25,
            seed: 0,
            threads: None,
            tile_px: 8,
        }
    }
}
