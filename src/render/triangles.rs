//! Ray/triangle tests: the watertight algorithm of Woop, Benthin and Wald ("Watertight
//! Ray/Triangle Intersection", JCGT 2(1), 2013), scalar and four triangles at a time.
//!
//! Shared edges are evaluated from the same two ray-relative vertices in every triangle, so a ray
//! through an edge hits at least one of its triangles (obvhs's Möller–Trumbore test can leave
//! cracks); exact zeros are re-evaluated in f64. The 4-wide version does the same f32 operations
//! in the same order per lane, so it returns bit-identical results to the scalar one.

use glam::{BVec4A, Mat4, Vec3A, Vec4};

use super::ray::{Hit, Ray};

/// A triangle's three vertices, stored in BVH order.
#[derive(Clone, Copy, Debug, Default)]
pub struct TrianglePositions(pub [Vec3A; 3]);

/// Woop et al.'s watertight ray/triangle test: `Some((t, b1, b2))` for `tmin < t < tmax`.
/// Shared edges are evaluated from the same two vertices in every triangle, so a ray through an
/// edge hits at least one of its triangles; exact zeros are re-evaluated in f64.
#[inline(always)]
#[must_use]
pub fn intersect_triangle<const KZ: usize>(
    tri: &TrianglePositions,
    ray: &Ray,
    tmax: f32,
) -> Option<(f32, f32, f32)> {
    let (a, b, c) = (tri.0[0] - ray.origin, tri.0[1] - ray.origin, tri.0[2] - ray.origin);
    let s = ray.shear;
    let shear_xy = |p: Vec3A| -> (f32, f32, f32) {
        let (px, py, pz) = match KZ {
            0 => (p.y, p.z, p.x),
            1 => (p.z, p.x, p.y),
            _ => (p.x, p.y, p.z),
        };
        (px - s.x * pz, py - s.y * pz, pz)
    };
    let (ax, ay, az) = shear_xy(a);
    let (bx, by, bz) = shear_xy(b);
    let (cx, cy, cz) = shear_xy(c);
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let f = f64::from;
        u = (f(cx) * f(by) - f(cy) * f(bx)) as f32;
        v = (f(ax) * f(cy) - f(ay) * f(cx)) as f32;
        w = (f(bx) * f(ay) - f(by) * f(ax)) as f32;
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    let t_scaled = (u * az + v * bz + w * cz) * s.z;
    let inv_det = 1.0 / det;
    let t = t_scaled * inv_det;
    (t > ray.tmin && t < tmax).then_some((t, v * inv_det, w * inv_det))
}

/// The triangle test for a ray, dispatched on its dominant axis (for use inside other traversals).
#[must_use]
pub fn intersect_any_axis(tri: &TrianglePositions, ray: &Ray, tmax: f32) -> Option<(f32, f32, f32)> {
    match ray.kz {
        0 => intersect_triangle::<0>(tri, ray, tmax),
        1 => intersect_triangle::<1>(tri, ray, tmax),
        _ => intersect_triangle::<2>(tri, ray, tmax),
    }
}

/// A ray's shear constants (Woop's Sx, Sy, Sz) splat across four lanes: the same for every ray
/// of one direction, so a beam splats them once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LaneShear {
    x: Vec4,
    y: Vec4,
    z: Vec4,
}

impl LaneShear {
    /// `ray`'s constants.
    #[inline(always)]
    pub(crate) fn of(ray: &Ray) -> Self {
        let s = ray.shear;
        Self { x: Vec4::splat(s.x), y: Vec4::splat(s.y), z: Vec4::splat(s.z) }
    }
}

/// [`TriangleGroup::edges`]: per lane the edge functions, the vertices' sheared depths, and
/// whether the ray passes inside the edges or exactly through one.
struct Edges {
    u: Vec4,
    v: Vec4,
    w: Vec4,
    az: Vec4,
    bz: Vec4,
    cz: Vec4,
    exact_zero: BVec4A,
    inside: BVec4A,
}

/// Up to four triangles in structure-of-arrays form: `v[vertex][axis]` holds that coordinate
/// for the four lanes. Short groups repeat their first triangle (same slot, same hit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleGroup {
    v: [[Vec4; 3]; 3],
    /// BVH slot of each lane's triangle.
    slots: [u32; 4],
}

impl TriangleGroup {
    /// A group of the given BVH slots (1 to 4) from the scene's triangles in BVH order.
    #[must_use]
    pub fn new(slots: &[u32], triangles: &[TrianglePositions]) -> Self {
        let lane_slots: [u32; 4] = std::array::from_fn(|i| slots[if i < slots.len() { i } else { 0 }]);
        let lane = |i: usize, vertex: usize| triangles[lane_slots[i] as usize].0[vertex];
        let v = std::array::from_fn(|vertex| {
            let p: [Vec3A; 4] = std::array::from_fn(|i| lane(i, vertex));
            [
                Vec4::new(p[0].x, p[1].x, p[2].x, p[3].x),
                Vec4::new(p[0].y, p[1].y, p[2].y, p[3].y),
                Vec4::new(p[0].z, p[1].z, p[2].z, p[3].z),
            ]
        });
        Self { v, slots: lane_slots }
    }

    /// The BVH slots of the four lanes (a short group repeats its first).
    #[cfg(test)]
    #[must_use]
    pub fn slots(&self) -> [u32; 4] {
        self.slots
    }

    /// Re-reads the group's triangles (after the scene's vertices moved) and returns the box
    /// around them.
    pub fn refresh(&mut self, triangles: &[TrianglePositions]) -> (Vec3A, Vec3A) {
        let lanes = self.slots.map(|slot| &triangles[slot as usize].0);
        let (mut lo, mut hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        for (k, vertex) in self.v.iter_mut().enumerate() {
            let p = lanes.map(|t| t[k]);
            // A 4×4 transpose turns the four lanes' points into x, y and z rows.
            let rows =
                Mat4::from_cols(p[0].extend(0.0), p[1].extend(0.0), p[2].extend(0.0), p[3].extend(0.0))
                    .transpose();
            *vertex = [rows.x_axis, rows.y_axis, rows.z_axis];
            lo = lo.min(p[0].min(p[1]).min(p[2].min(p[3])));
            hi = hi.max(p[0].max(p[1]).max(p[2].max(p[3])));
        }
        (lo, hi)
    }

    fn lane(&self, i: usize) -> TrianglePositions {
        TrianglePositions(std::array::from_fn(|k| {
            Vec3A::new(self.v[k][0][i], self.v[k][1][i], self.v[k][2][i])
        }))
    }

    /// The edge functions of the four triangles for `ray` (Woop et al.'s `U`, `V`, `W`) and the
    /// sheared depths of their vertices.
    #[inline(always)]
    fn edges<const KZ: usize>(&self, ray: &Ray, shear: &LaneShear) -> Edges {
        let o = ray.origin;
        let (sx, sy) = (shear.x, shear.y);
        let shear_xy = |p: &[Vec4; 3]| -> (Vec4, Vec4, Vec4) {
            let (x, y, z) = (p[0] - Vec4::splat(o.x), p[1] - Vec4::splat(o.y), p[2] - Vec4::splat(o.z));
            let (px, py, pz) = match KZ {
                0 => (y, z, x),
                1 => (z, x, y),
                _ => (x, y, z),
            };
            (px - sx * pz, py - sy * pz, pz)
        };
        let (ax, ay, az) = shear_xy(&self.v[0]);
        let (bx, by, bz) = shear_xy(&self.v[1]);
        let (cx, cy, cz) = shear_xy(&self.v[2]);
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        let zero = Vec4::ZERO;
        let exact_zero = u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero);
        let negative = u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero);
        let positive = u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero);
        Edges { u, v, w, az, bz, cz, exact_zero, inside: !(negative & positive) }
    }

    /// Whether any of the four is hit with `tmin < t < tmax`: `intersect(..).is_some()`, without
    /// finding which.
    #[inline(always)]
    #[must_use]
    pub fn occludes<const KZ: usize>(&self, ray: &Ray, tmax: f32) -> bool {
        self.occludes_sheared::<KZ>(ray, &LaneShear::of(ray), tmax)
    }

    /// [`TriangleGroup::occludes`] with the ray's shear constants already splat (`shear` must be
    /// `LaneShear::of(ray)`, or of a ray with the same direction).
    #[inline(always)]
    #[must_use]
    pub(crate) fn occludes_sheared<const KZ: usize>(&self, ray: &Ray, shear: &LaneShear, tmax: f32) -> bool {
        let Edges { u, v, w, az, bz, cz, exact_zero, inside } = self.edges::<KZ>(ray, shear);
        if !(inside | exact_zero).any() {
            return false;
        }
        let zero = Vec4::ZERO;
        let det = u + v + w;
        // The same operations as `intersect`, so the same `t`.
        let t = (u * az + v * bz + w * cz) * shear.z * (Vec4::ONE / det);
        let accept = inside
            & det.cmpne(zero)
            & t.cmpgt(Vec4::splat(ray.tmin))
            & t.cmplt(Vec4::splat(tmax))
            & !exact_zero;
        if accept.any() {
            return true;
        }
        let mask = exact_zero.bitmask();
        (0..4).any(|lane| {
            mask & (1 << lane) != 0 && intersect_triangle::<KZ>(&self.lane(lane), ray, tmax).is_some()
        })
    }

    /// The closest hit among the four with `tmin < t < tmax` (the lowest lane on a tie).
    #[inline(always)]
    #[must_use]
    pub fn intersect<const KZ: usize>(&self, ray: &Ray, tmax: f32) -> Option<Hit> {
        let Edges { u, v, w, az, bz, cz, exact_zero, inside } = self.edges::<KZ>(ray, &LaneShear::of(ray));
        let s = ray.shear;
        let zero = Vec4::ZERO;
        // Most tests miss every edge: skip the division (the answer is the same).
        if !(inside | exact_zero).any() {
            return None;
        }
        let det = u + v + w;
        let t_scaled = (u * az + v * bz + w * cz) * Vec4::splat(s.z);
        let inv_det = Vec4::ONE / det;
        let t = t_scaled * inv_det;
        let accept: BVec4A = inside
            & det.cmpne(zero)
            & t.cmpgt(Vec4::splat(ray.tmin))
            & t.cmplt(Vec4::splat(tmax))
            & !exact_zero;
        let mut best: Option<Hit> = None;
        let mut best_t = tmax;
        if accept.any() {
            let candidates = Vec4::select(accept, t, Vec4::INFINITY);
            let nearest = candidates.min_element();
            let lane = candidates.cmpeq(Vec4::splat(nearest)).bitmask().trailing_zeros() as usize;
            best_t = nearest;
            best = Some(Hit {
                t: nearest,
                slot: self.slots[lane],
                b1: v[lane] * inv_det[lane],
                b2: w[lane] * inv_det[lane],
            });
        }
        if exact_zero.any() {
            // Rays through a vertex or an edge: the scalar test's f64 path decides, ties going
            // to the lower slot as everywhere else.
            let mask = exact_zero.bitmask();
            for lane in 0..4 {
                if mask & (1 << lane) != 0 {
                    let limit = if best.is_some() { super::ray::next_float_up(best_t) } else { best_t };
                    if let Some((t, b1, b2)) = intersect_triangle::<KZ>(&self.lane(lane), ray, limit) {
                        let hit = Hit { t, slot: self.slots[lane], b1, b2 };
                        if best.is_none_or(|b| t < b.t || (t == b.t && hit.slot < b.slot)) {
                            best_t = t;
                            best = Some(hit);
                        }
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_ray_through_a_shared_edge_falls_through() {
        // Two triangles sharing the diagonal of a unit square; rays exactly through the diagonal.
        let quad = [
            TrianglePositions([Vec3A::ZERO, Vec3A::X, Vec3A::new(1.0, 1.0, 0.0)]),
            TrianglePositions([Vec3A::ZERO, Vec3A::new(1.0, 1.0, 0.0), Vec3A::Y]),
        ];
        for i in 1..100 {
            let s = i as f32 / 100.0;
            let ray = Ray::new(
                Vec3A::new(s - 0.013, s + 0.007, 1.0),
                Vec3A::new(0.013, -0.007, -1.0),
                0.0,
                f32::MAX,
            );
            let hits = quad.iter().filter(|t| intersect_any_axis(t, &ray, f32::MAX).is_some()).count();
            assert!(hits >= 1, "ray {s} fell through the crack");
        }
        let ray = Ray::new(Vec3A::new(0.25, 0.5, 2.0), -Vec3A::Z, 0.0, f32::MAX);
        let (t, b1, b2) = intersect_any_axis(&quad[1], &ray, f32::MAX).unwrap();
        assert!((t - 2.0).abs() < 1e-6);
        let p = quad[1].0[0] * (1.0 - b1 - b2) + quad[1].0[1] * b1 + quad[1].0[2] * b2;
        assert!((p - Vec3A::new(0.25, 0.5, 0.0)).length() < 1e-6, "{p}");
        assert!(intersect_any_axis(&quad[0], &ray, f32::MAX).is_none());
        assert!(intersect_any_axis(&quad[1], &ray, 1.5).is_none(), "tmax respected");
    }

    #[test]
    fn groups_agree_bit_for_bit_with_the_scalar_test() {
        let tris: Vec<TrianglePositions> = (0..4)
            .map(|i| {
                let z = -0.1 * i as f32;
                TrianglePositions([
                    Vec3A::new(-1.0, -1.0, z),
                    Vec3A::new(1.0, -1.0, z + 0.05),
                    Vec3A::new(0.0, 1.0, z),
                ])
            })
            .collect();
        for count in 1..=4usize {
            let slots: Vec<u32> = (0..count as u32).rev().collect();
            let group = TriangleGroup::new(&slots, &tris);
            for k in 0..200 {
                let x = (k % 20) as f32 * 0.11 - 1.05;
                let y = (k / 20) as f32 * 0.21 - 1.0;
                let ray =
                    Ray::new(Vec3A::new(x, y, 3.0), Vec3A::new(0.01, 0.02, -1.0).normalize(), 0.0, f32::MAX);
                let scalar = slots
                    .iter()
                    .filter_map(|&slot| {
                        intersect_any_axis(&tris[slot as usize], &ray, f32::MAX).map(|(t, b1, b2)| Hit {
                            t,
                            slot,
                            b1,
                            b2,
                        })
                    })
                    .min_by(|a, b| a.t.total_cmp(&b.t));
                let simd = group.intersect::<2>(&ray, f32::MAX);
                assert_eq!(simd, scalar, "count {count} ray {k}");
            }
        }
    }
}
