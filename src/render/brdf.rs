//! The glTF 2.0 metallic-roughness BRDF (glTF 2.0 specification, appendix B): Lambert diffuse plus
//! GGX/Trowbridge-Reitz specular with the height-correlated Smith visibility term and
//! Fresnel-Schlick, and importance sampling for the path tracer.
//!
//! Directions are in a local shading frame where the normal is +Z; all vectors are unit length.

use std::f32::consts::PI;

use glam::{Vec2, Vec3, Vec3A};

/// The shading parameters at a surface point, after textures and vertex colours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceMaterial {
    /// Linear base colour (factor × texture × vertex colour).
    pub base_color: Vec3,
    /// Metalness in [0, 1].
    pub metallic: f32,
    /// Perceptual roughness in [0, 1] (α = roughness²).
    pub roughness: f32,
    /// A purely Lambertian surface of albedo `base_color` (a test material; glTF has none).
    pub lambert_only: bool,
}

// Roughness below this makes the GGX lobe a near-delta that point lights cannot hit and that
// importance sampling turns into fireflies; 0.03² keeps the lobe finite.
const MIN_ALPHA: f32 = 0.03 * 0.03;

impl SurfaceMaterial {
    /// The diffuse colour c_diff = lerp(base, black, metallic).
    #[must_use]
    pub fn diffuse_color(&self) -> Vec3 {
        if self.lambert_only {
            self.base_color
        } else {
            self.base_color * (1.0 - self.metallic)
        }
    }

    /// F0 = lerp(0.04, base, metallic).
    #[must_use]
    pub fn f0(&self) -> Vec3 {
        Vec3::splat(0.04).lerp(self.base_color, self.metallic)
    }

    fn alpha(&self) -> f32 {
        (self.roughness * self.roughness).max(MIN_ALPHA)
    }

    /// f(v, l) per the glTF spec; zero when either direction is below the surface.
    #[must_use]
    pub fn eval(&self, v: Vec3A, l: Vec3A) -> Vec3 {
        let (nv, nl) = (v.z, l.z);
        if nv <= 0.0 || nl <= 0.0 {
            return Vec3::ZERO;
        }
        if self.lambert_only {
            return self.base_color / PI;
        }
        let h = (v + l).normalize();
        let vh = v.dot(h).max(0.0);
        let fresnel = self.f0() + (Vec3::ONE - self.f0()) * (1.0 - vh).powi(5);
        let alpha = self.alpha();
        let specular = fresnel * (ggx_d(h.z, alpha) * smith_visibility(nl, nv, alpha));
        let diffuse = (Vec3::ONE - fresnel) * self.diffuse_color() / PI;
        diffuse + specular
    }

    /// The probability of choosing the specular lobe when sampling.
    fn specular_probability(&self) -> f32 {
        if self.lambert_only {
            return 0.0;
        }
        let spec = self.f0().max_element();
        let diff = self.diffuse_color().max_element() * (1.0 - spec);
        (spec / (spec + diff).max(1e-6)).clamp(0.1, 0.9)
    }

    /// The density (solid angle) with which [`Self::sample`] picks `l` given `v`.
    #[must_use]
    pub fn pdf(&self, v: Vec3A, l: Vec3A) -> f32 {
        if v.z <= 0.0 || l.z <= 0.0 {
            return 0.0;
        }
        let p_spec = self.specular_probability();
        let diffuse = l.z / PI;
        if p_spec == 0.0 {
            return diffuse;
        }
        let h = (v + l).normalize();
        let specular = ggx_d(h.z, self.alpha()) * h.z / (4.0 * v.dot(h).max(1e-8));
        (1.0 - p_spec) * diffuse + p_spec * specular
    }

    /// Samples an incoming direction for outgoing `v` from two uniforms; `None` below the surface.
    #[must_use]
    pub fn sample(&self, v: Vec3A, u: Vec2, lobe_choice: f32) -> Option<Vec3A> {
        let l = if lobe_choice < self.specular_probability() {
            let h = sample_ggx_normal(u, self.alpha());
            2.0 * v.dot(h) * h - v
        } else {
            cosine_hemisphere(u)
        };
        (l.z > 0.0).then_some(l)
    }
}

/// The GGX normal distribution D(h) with α = roughness².
#[must_use]
pub fn ggx_d(nh: f32, alpha: f32) -> f32 {
    if nh <= 0.0 {
        return 0.0;
    }
    let a2 = alpha * alpha;
    let d = nh * nh * (a2 - 1.0) + 1.0;
    a2 / (PI * d * d)
}

/// The height-correlated Smith visibility V = G / (4 |n·l| |n·v|), glTF appendix B.
#[must_use]
pub fn smith_visibility(nl: f32, nv: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let gl = nl + (a2 + (1.0 - a2) * nl * nl).sqrt();
    let gv = nv + (a2 + (1.0 - a2) * nv * nv).sqrt();
    1.0 / (gl * gv)
}

/// A cosine-weighted direction on the +Z hemisphere (Malley's method, concentric disk mapping).
#[must_use]
pub fn cosine_hemisphere(u: Vec2) -> Vec3A {
    let d = concentric_disk(u);
    Vec3A::new(d.x, d.y, (1.0 - d.length_squared()).max(0.0).sqrt())
}

/// Shirley–Chiu's concentric map of the unit square onto the unit disk.
fn concentric_disk(u: Vec2) -> Vec2 {
    let p = 2.0 * u - Vec2::ONE;
    if p == Vec2::ZERO {
        return Vec2::ZERO;
    }
    let (r, theta) = if p.x.abs() > p.y.abs() {
        (p.x, PI / 4.0 * (p.y / p.x))
    } else {
        (p.y, PI / 2.0 - PI / 4.0 * (p.x / p.y))
    };
    Vec2::new(r * theta.cos(), r * theta.sin())
}

/// A microfacet normal distributed as D(h)·(n·h).
fn sample_ggx_normal(u: Vec2, alpha: f32) -> Vec3A {
    let a2 = alpha * alpha;
    let cos2 = (1.0 - u.x) / (1.0 + (a2 - 1.0) * u.x);
    let cos_theta = cos2.sqrt();
    let sin_theta = (1.0 - cos2).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3A::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta)
}

/// An orthonormal frame around a unit normal (Duff et al. 2017, "Building an orthonormal basis,
/// revisited").
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    tangent: Vec3A,
    bitangent: Vec3A,
    normal: Vec3A,
}

impl Frame {
    /// The frame with `normal` as +Z.
    #[must_use]
    pub fn new(normal: Vec3A) -> Self {
        let sign = 1.0f32.copysign(normal.z);
        let a = -1.0 / (sign + normal.z);
        let b = normal.x * normal.y * a;
        let tangent = Vec3A::new(1.0 + sign * normal.x * normal.x * a, sign * b, -sign * normal.x);
        let bitangent = Vec3A::new(b, sign + normal.y * normal.y * a, -normal.y);
        Self { tangent, bitangent, normal }
    }

    /// World → local.
    #[must_use]
    pub fn to_local(self, w: Vec3A) -> Vec3A {
        Vec3A::new(w.dot(self.tangent), w.dot(self.bitangent), w.dot(self.normal))
    }

    /// Local → world.
    #[must_use]
    pub fn to_world(self, l: Vec3A) -> Vec3A {
        self.tangent * l.x + self.bitangent * l.y + self.normal * l.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dielectric(base: f32, roughness: f32) -> SurfaceMaterial {
        SurfaceMaterial { base_color: Vec3::splat(base), metallic: 0.0, roughness, lambert_only: false }
    }

    #[test]
    fn normal_incidence_roughness_one_has_the_closed_form() {
        // H = N, F = F0 = 0.04, D = 1/π (α = 1), V = 1/4 → f = 0.96ρ/π + 0.04/(4π).
        let m = dielectric(0.5, 1.0);
        let f = m.eval(Vec3A::Z, Vec3A::Z);
        let expected = (0.96 * 0.5 + 0.01) / PI;
        assert!((f.x - expected).abs() < 1e-6, "{f} vs {expected}");
    }

    #[test]
    fn sampling_matches_the_pdf() {
        // E[f cos / pdf] over sampled directions equals the hemispherical integral, estimated
        // independently with uniform sampling.
        let m = dielectric(0.6, 0.4);
        let v = Vec3A::new(0.5, 0.0, 0.866_025_4);
        let n = 200_000u32;
        let (mut importance, mut uniform) = (0.0f64, 0.0f64);
        for i in 0..n {
            let u = Vec2::new(unit(i, 0), unit(i, 1));
            if let Some(l) = m.sample(v, u, unit(i, 2)) {
                let pdf = m.pdf(v, l);
                importance += f64::from(m.eval(v, l).x * l.z / pdf);
            }
            let z = unit(i, 3);
            let phi = 2.0 * PI * unit(i, 4);
            let r = (1.0 - z * z).sqrt();
            let l = Vec3A::new(r * phi.cos(), r * phi.sin(), z);
            uniform += f64::from(m.eval(v, l).x * l.z * 2.0 * PI);
        }
        let (a, b) = (importance / f64::from(n), uniform / f64::from(n));
        assert!((a - b).abs() < 0.01 * b, "importance {a} vs uniform {b}");
        assert!(a < 1.0 && a > 0.4, "{a}");
    }

    fn unit(i: u32, d: u64) -> f32 {
        crate::render::sampling::unit_f32(crate::render::sampling::hash(&[u64::from(i), d]))
    }

    #[test]
    fn frame_is_orthonormal() {
        for n in [Vec3A::Z, -Vec3A::Z, Vec3A::new(0.3, -0.8, 0.2).normalize()] {
            let f = Frame::new(n);
            let w = Vec3A::new(0.1, 0.7, -0.3);
            assert!((f.to_world(f.to_local(w)) - w).length() < 1e-5);
            assert!((f.to_local(n) - Vec3A::Z).length() < 1e-5);
        }
    }
}
