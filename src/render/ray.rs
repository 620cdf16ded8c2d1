//! The ray and its hit, and the float helpers every traversal shares (`better`, `limit_after`,
//! `next_float_up`): the leaf of the tracer that `traverse`, `packet` and `triangles` all use,
//! so none of them needs another for these.

use glam::Vec3A;

/// A ray with the per-ray constants of the box and triangle tests precomputed.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Origin.
    pub origin: Vec3A,
    /// Direction (need not be unit length; `t` is in units of it).
    pub direction: Vec3A,
    /// Hits closer than this are ignored.
    pub tmin: f32,
    /// Hits further than this are ignored.
    pub tmax: f32,
    pub(super) inv_direction: Vec3A,
    /// origin × inv_direction, so a slab distance is one multiply and one subtract.
    pub(super) origin_scaled: Vec3A,
    /// Per axis, whether the direction is negative (the far plane comes first).
    pub(super) negative: [bool; 3],
    /// Woop's shear constants (Sx, Sy, Sz) for the dominant axis `kz`.
    pub(crate) shear: Vec3A,
    pub(crate) kz: u8,
}

/// Largest inverse direction component: a zero component gets this, not ∞, so the slab test's
/// `plane·inv − origin·inv` never meets 0·∞ or ∞ − ∞ (coordinates stay below 10⁸ m).
const MAX_INVERSE: f32 = 1e30;

fn safe_inverse(x: f32) -> f32 {
    // Clamping at 1/ε instead (as before) let a ray in a mirror plane, its origin 1e-10 off it
    // by rounding, "leave" the seam's boxes within the scene: the whole plane missed the head.
    if x == 0.0 {
        MAX_INVERSE.copysign(x)
    } else {
        (1.0 / x).clamp(-MAX_INVERSE, MAX_INVERSE)
    }
}

impl Ray {
    /// A ray from `origin` along `direction`, accepting hits with `tmin < t < tmax`.
    #[must_use]
    pub fn new(origin: Vec3A, direction: Vec3A, tmin: f32, tmax: f32) -> Self {
        let abs = direction.abs();
        let kz = if abs.x >= abs.y && abs.x >= abs.z {
            0
        } else if abs.y >= abs.z {
            1
        } else {
            2
        };
        let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
        let dz = direction[kz];
        let shear = Vec3A::new(direction[kx] / dz, direction[ky] / dz, 1.0 / dz);
        let inv_direction =
            Vec3A::new(safe_inverse(direction.x), safe_inverse(direction.y), safe_inverse(direction.z));
        let negative = [inv_direction.x < 0.0, inv_direction.y < 0.0, inv_direction.z < 0.0];
        let origin_scaled = origin * inv_direction;
        Self { origin, direction, tmin, tmax, inv_direction, origin_scaled, negative, shear, kz: kz as u8 }
    }

    /// The point at distance `t`.
    #[must_use]
    pub fn at(&self, t: f32) -> Vec3A {
        self.origin + self.direction * t
    }
}

/// Where a ray hit: distance and barycentrics (P = (1−b1−b2)·v0 + b1·v1 + b2·v2) of the
/// triangle in BVH order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the ray, in units of its direction.
    pub t: f32,
    /// Index into the scene's triangles in BVH order.
    pub slot: u32,
    /// Barycentric weight of the second vertex.
    pub b1: f32,
    /// Barycentric weight of the third vertex.
    pub b2: f32,
}

/// The bound a ray's further hits must stay below to compete with `t`: the next float up, so a
/// hit at exactly `t` with a lower slot still wins the tie.
#[inline(always)]
pub(crate) fn limit_after(t: f32) -> f32 {
    next_float_up(t)
}

/// The least float above `t` (`f32::next_up`, which is newer than our MSRV).
#[inline(always)]
pub(crate) fn next_float_up(t: f32) -> f32 {
    let bits = t.to_bits();
    if t.is_nan() || t == f32::INFINITY {
        t
    } else if t == 0.0 {
        f32::from_bits(1)
    } else if bits >> 31 == 0 {
        f32::from_bits(bits + 1)
    } else {
        f32::from_bits(bits - 1)
    }
}

/// Whether `hit` beats `best`: nearer, or as near with a lower slot.
#[inline(always)]
pub(crate) fn better(hit: &Hit, best: &Option<Hit>) -> bool {
    best.is_none_or(|b| hit.t < b.t || (hit.t == b.t && hit.slot < b.slot))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_float_up_is_the_neighbour_above() {
        for t in [1.0f32, 0.37, 1e-30, -2.5, -1e-30, 1e30] {
            let up = next_float_up(t);
            assert!(up > t, "{t}");
            assert_eq!(up.to_bits().abs_diff(t.to_bits()), 1, "{t}");
        }
        assert_eq!(next_float_up(0.0), f32::from_bits(1));
        assert_eq!(next_float_up(-0.0), f32::from_bits(1));
        assert_eq!(next_float_up(f32::INFINITY), f32::INFINITY);
    }
}
