//! Lights: directional lights given by irradiance, and the environment (constant or gradient sky)
//! that also fills the background.

use glam::{Vec3, Vec3A};

/// A light infinitely far away: parallel rays from `direction_to_light`, delivering `irradiance`
/// (W/m², per RGB channel) on a surface facing it. A Lambertian surface of albedo ρ facing it has
/// radiance ρ·E/π.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction from the surface towards the light.
    pub direction_to_light: Vec3A,
    /// Irradiance on a surface perpendicular to the light, linear RGB.
    pub irradiance: Vec3,
}

impl DirectionalLight {
    /// A white light from `towards_light` (normalised here) with irradiance `irradiance_w_m2`.
    #[must_use]
    pub fn new(towards_light: Vec3, irradiance_w_m2: f32) -> Self {
        Self {
            direction_to_light: Vec3A::from(towards_light.normalize()),
            irradiance: Vec3::splat(irradiance_w_m2),
        }
    }
}

/// The radiance arriving from infinitely far away along rays that hit nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Environment {
    /// The same radiance in every direction.
    Constant(Vec3),
    /// A sky: `zenith` straight up, `horizon` at the horizon, `ground` straight down, linearly
    /// blended in the direction's y.
    Gradient {
        /// Radiance straight up (+Y).
        zenith: Vec3,
        /// Radiance at the horizon.
        horizon: Vec3,
        /// Radiance straight down.
        ground: Vec3,
    },
}

impl Environment {
    /// The default sky: a pale blue-grey dome over a darker warm ground, dim enough that the key
    /// light dominates (a white surface facing up gets about 0.18 from it, the key gives 0.76).
    pub const DEFAULT_SKY: Environment = Environment::Gradient {
        zenith: Vec3::new(0.16, 0.18, 0.23),
        horizon: Vec3::new(0.16, 0.16, 0.17),
        ground: Vec3::new(0.06, 0.055, 0.05),
    };

    /// Radiance along unit `direction`.
    #[must_use]
    pub fn radiance(&self, direction: Vec3A) -> Vec3 {
        match *self {
            Environment::Constant(c) => c,
            Environment::Gradient { zenith, horizon, ground } => {
                let y = direction.y.clamp(-1.0, 1.0);
                if y >= 0.0 {
                    horizon.lerp(zenith, y)
                } else {
                    horizon.lerp(ground, -y)
                }
            }
        }
    }
}

/// The default studio lighting: a key light from the camera's upper left, a dimmer fill from the
/// right, both in front of the subject (who looks along +Z).
#[must_use]
pub fn default_lights() -> Vec<DirectionalLight> {
    vec![
        DirectionalLight::new(Vec3::new(-0.5, 0.6, 0.8), 2.4),
        DirectionalLight::new(Vec3::new(0.7, 0.1, 0.6), 0.7),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_hits_its_three_keys() {
        let sky = Environment::DEFAULT_SKY;
        let Environment::Gradient { zenith, horizon, ground } = sky else { unreachable!() };
        assert_eq!(sky.radiance(Vec3A::Y), zenith);
        assert_eq!(sky.radiance(Vec3A::X), horizon);
        assert_eq!(sky.radiance(-Vec3A::Y), ground);
        let light = DirectionalLight::new(Vec3::new(0.0, 3.0, 4.0), 2.0);
        assert!((light.direction_to_light.length() - 1.0).abs() < 1e-6);
    }
}
