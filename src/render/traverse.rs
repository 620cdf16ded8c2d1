//! Our own traversal over obvhs-built BVH2 nodes: each flat node holds both children's boxes
//! (one fetch tests two boxes), children are visited near-first, the stack is a fixed array with
//! a heap overflow (obvhs's fixed stacks overwrite their top slot when full), and triangles are
//! tested with the watertight algorithm of Woop, Benthin and Wald (JCGT 2(1), 2013).
//!
//! Measured on the 20k-triangle displaced sphere (benches/render.rs), this is faster than
//! `Bvh2::ray_traverse` with the same triangle test; see the report in the merge note.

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
    inv_direction: Vec3A,
    /// Woop's shear constants (Sx, Sy, Sz) for the dominant axis `kz`.
    shear: Vec3A,
    kz: u8,
}

fn safe_inverse(x: f32) -> f32 {
    // A huge finite value instead of ∞ keeps 0·∞ = NaN out of the slab test.
    if x.abs() <= f32::EPSILON {
        1.0 / f32::EPSILON.copysign(x)
    } else {
        1.0 / x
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
        Self { origin, direction, tmin, tmax, inv_direction, shear, kz: kz as u8 }
    }

    /// The point at distance `t`.
    #[must_use]
    pub fn at(&self, t: f32) -> Vec3A {
        self.origin + self.direction * t
    }
}

/// A triangle's three vertices, stored in BVH order.
#[derive(Clone, Copy, Debug, Default)]
pub struct TrianglePositions(pub [Vec3A; 3]);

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
    (t > ray.tmin && t < tmax).then(|| (t, v * inv_det, w * inv_det))
}

/// Two children's boxes and references; a child with `count > 0` is a leaf of `count`
/// triangles starting at slot `index`, otherwise it is flat node `index`.
#[derive(Clone, Copy, Debug)]
pub struct FlatNode {
    /// min of child 0, max of child 0, min of child 1, max of child 1.
    pub bounds: [Vec3A; 4],
    /// Node index or first triangle slot of each child.
    pub index: [u32; 2],
    /// Triangle count of each child (0 = inner node).
    pub count: [u32; 2],
}

impl FlatNode {
    /// A box no ray enters (used as the second child of a single-leaf tree).
    pub const EMPTY_BOUNDS: [Vec3A; 2] = [Vec3A::splat(f32::MAX), Vec3A::splat(f32::MIN)];
}

#[derive(Clone, Copy)]
struct Entry {
    index: u32,
    count: u32,
    t_near: f32,
}

const STACK_SIZE: usize = 48;

/// A fixed stack that spills to the heap instead of overwriting (the guard obvhs lacks).
struct Stack {
    fixed: [Entry; STACK_SIZE],
    len: usize,
    overflow: Vec<Entry>,
}

impl Stack {
    #[inline(always)]
    fn new() -> Self {
        Self { fixed: [Entry { index: 0, count: 0, t_near: 0.0 }; STACK_SIZE], len: 0, overflow: Vec::new() }
    }
    #[inline(always)]
    fn push(&mut self, e: Entry) {
        if self.len < STACK_SIZE {
            self.fixed[self.len] = e;
            self.len += 1;
        } else {
            self.overflow.push(e);
        }
    }
    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        if let Some(e) = self.overflow.pop() {
            return Some(e);
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        Some(self.fixed[self.len])
    }
}

#[inline(always)]
fn slab(min: Vec3A, max: Vec3A, ray: &Ray, tmax: f32) -> f32 {
    let t0 = (min - ray.origin) * ray.inv_direction;
    let t1 = (max - ray.origin) * ray.inv_direction;
    let near = t0.min(t1).max_element().max(ray.tmin);
    let far = t0.max(t1).min_element().min(tmax);
    if near <= far {
        near
    } else {
        f32::INFINITY
    }
}

/// The closest hit, or `None`. `ANY` stops at the first hit (shadow rays).
#[inline(always)]
fn traverse<const KZ: usize, const ANY: bool>(
    nodes: &[FlatNode],
    tris: &[TrianglePositions],
    ray: &Ray,
) -> Option<Hit> {
    if nodes.is_empty() {
        return None;
    }
    let mut stack = Stack::new();
    let mut best: Option<Hit> = None;
    let mut tmax = ray.tmax;
    let mut current = Entry { index: 0, count: 0, t_near: 0.0 };
    loop {
        if current.count == 0 {
            let node = &nodes[current.index as usize];
            let t0 = slab(node.bounds[0], node.bounds[1], ray, tmax);
            let t1 = slab(node.bounds[2], node.bounds[3], ray, tmax);
            let e0 = Entry { index: node.index[0], count: node.count[0], t_near: t0 };
            let e1 = Entry { index: node.index[1], count: node.count[1], t_near: t1 };
            match (t0 < f32::INFINITY, t1 < f32::INFINITY) {
                (true, true) => {
                    let (near, far) = if t0 <= t1 { (e0, e1) } else { (e1, e0) };
                    stack.push(far);
                    current = near;
                    continue;
                }
                (true, false) => {
                    current = e0;
                    continue;
                }
                (false, true) => {
                    current = e1;
                    continue;
                }
                (false, false) => {}
            }
        } else {
            for slot in current.index..current.index + current.count {
                if let Some((t, b1, b2)) = intersect_triangle::<KZ>(&tris[slot as usize], ray, tmax) {
                    best = Some(Hit { t, slot, b1, b2 });
                    if ANY {
                        return best;
                    }
                    tmax = t;
                }
            }
        }
        loop {
            let Some(e) = stack.pop() else { return best };
            if e.t_near <= tmax {
                current = e;
                break;
            }
        }
    }
}

/// The closest hit of `ray`.
#[must_use]
pub fn closest_hit(nodes: &[FlatNode], tris: &[TrianglePositions], ray: &Ray) -> Option<Hit> {
    match ray.kz {
        0 => traverse::<0, false>(nodes, tris, ray),
        1 => traverse::<1, false>(nodes, tris, ray),
        _ => traverse::<2, false>(nodes, tris, ray),
    }
}

/// Whether anything lies on `ray` between `tmin` and `tmax`.
#[must_use]
pub fn occluded(nodes: &[FlatNode], tris: &[TrianglePositions], ray: &Ray) -> bool {
    match ray.kz {
        0 => traverse::<0, true>(nodes, tris, ray),
        1 => traverse::<1, true>(nodes, tris, ray),
        _ => traverse::<2, true>(nodes, tris, ray),
    }
    .is_some()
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
    fn the_stack_spills_instead_of_overwriting() {
        let mut stack = Stack::new();
        for i in 0..(STACK_SIZE as u32 + 10) {
            stack.push(Entry { index: i, count: 0, t_near: 0.0 });
        }
        for i in (0..(STACK_SIZE as u32 + 10)).rev() {
            assert_eq!(stack.pop().unwrap().index, i);
        }
        assert!(stack.pop().is_none());
    }
}
