//! Coherent rays traced together: a packet of `4·K` rays (neighbouring camera rays, or shadow
//! rays of neighbouring points towards one light) walks the BVH once. Each node's two boxes are
//! tested against every ray of the packet with 4-wide operations (rays across the lanes), and a
//! leaf tests only the rays that entered it, each with the single-ray four-triangle groups.
//!
//! The answers are exactly those of tracing the rays one at a time (`traverse`): per ray, every
//! box test is the same arithmetic, boxes are tested conservatively, and the closest hit is the
//! least `(t, slot)`, which no visiting order changes. So the renderer may group rays any way it
//! likes (tiles, threads) without changing a byte.

use glam::Vec4;

use super::stack::Stack;
use super::traverse::{ChildRef, FlatNode, Hit, Ray, TriangleGroup, SLAB_FAR_SCALE, SLAB_NEAR_SCALE};

/// Rays per 4-wide lane group; a packet holds `4 * K` rays.
const LANES: usize = 4;

/// The per-ray slab constants of a packet, structure-of-arrays: `inv[axis][k]` holds the inverse
/// direction component of rays `4k..4k+4`.
struct Lanes<const K: usize> {
    inv: [[Vec4; K]; 3],
    scaled: [[Vec4; K]; 3],
    tmin: [Vec4; K],
    /// Per axis whether the direction is negative, when all rays agree.
    signs: Option<[bool; 3]>,
}

impl<const K: usize> Lanes<K> {
    fn new(rays: &[Ray]) -> Self {
        let lane = |f: &dyn Fn(&Ray) -> f32| -> [Vec4; K] {
            std::array::from_fn(|k| Vec4::from_array(std::array::from_fn(|i| f(&rays[LANES * k + i]))))
        };
        Self {
            inv: [lane(&|r| r.inv_direction.x), lane(&|r| r.inv_direction.y), lane(&|r| r.inv_direction.z)],
            scaled: [
                lane(&|r| r.origin_scaled.x),
                lane(&|r| r.origin_scaled.y),
                lane(&|r| r.origin_scaled.z),
            ],
            tmin: lane(&|r| r.tmin),
            signs: rays.iter().all(|r| r.negative == rays[0].negative).then_some(rays[0].negative),
        }
    }

    /// Which rays (bit per ray, limited to `mask`) enter child `c` of `node` before their `tmax`,
    /// and the nearest entry distance among them.
    #[inline(always)]
    fn enter(&self, node: &FlatNode, c: usize, tmax: &[Vec4; K], mask: u32) -> (u32, f32) {
        let (lo, hi) = (c, c + 2);
        let lo_plane = [node.x[lo], node.y[lo], node.z[lo]].map(Vec4::splat);
        let hi_plane = [node.x[hi], node.y[hi], node.z[hi]].map(Vec4::splat);
        // With every ray's direction signs equal, each axis's near and far planes are known
        // without a min/max per lane (the values are the same either way).
        let (near_plane, far_plane) = match self.signs {
            Some(negative) => {
                let pick = |axis: usize, near: bool| {
                    if negative[axis] == near {
                        hi_plane[axis]
                    } else {
                        lo_plane[axis]
                    }
                };
                (
                    [pick(0, true), pick(1, true), pick(2, true)],
                    [pick(0, false), pick(1, false), pick(2, false)],
                )
            }
            None => (lo_plane, hi_plane),
        };
        let mut bits = 0;
        let mut nearest = Vec4::INFINITY;
        // `k` indexes several parallel lane arrays.
        #[allow(clippy::needless_range_loop)]
        for k in 0..K {
            if (mask >> (LANES * k)) & 0xF == 0 {
                continue;
            }
            let t = |plane: &[Vec4; 3], axis: usize| plane[axis] * self.inv[axis][k] - self.scaled[axis][k];
            let (near, far) = if self.signs.is_some() {
                (
                    t(&near_plane, 0).max(t(&near_plane, 1)).max(t(&near_plane, 2)),
                    t(&far_plane, 0).min(t(&far_plane, 1)).min(t(&far_plane, 2)),
                )
            } else {
                let (x0, x1) = (t(&near_plane, 0), t(&far_plane, 0));
                let (y0, y1) = (t(&near_plane, 1), t(&far_plane, 1));
                let (z0, z1) = (t(&near_plane, 2), t(&far_plane, 2));
                (x0.min(x1).max(y0.min(y1)).max(z0.min(z1)), x0.max(x1).min(y0.max(y1)).min(z0.max(z1)))
            };
            // Scaling after the max/min gives the same values as scaling each axis (rounding is
            // monotonic), as the single-ray test does.
            let near = (near * SLAB_NEAR_SCALE).max(self.tmin[k]);
            let far = (far * SLAB_FAR_SCALE).min(tmax[k]);
            let inside = near.cmple(far);
            bits |= inside.bitmask() << (LANES * k);
            nearest = nearest.min(Vec4::select(inside, near, Vec4::INFINITY));
        }
        (bits & mask, nearest.min_element())
    }
}

#[derive(Clone, Copy)]
struct Entry {
    child: ChildRef,
    mask: u32,
    t_near: f32,
}

/// Entries the stack holds in place.
const STACK_SIZE: usize = 48;

/// The bound a ray's further hits must stay below to compete with `t`: the next float up, so a
/// hit at exactly `t` with a lower slot still wins the tie.
#[inline(always)]
pub(super) fn limit_after(t: f32) -> f32 {
    next_float_up(t)
}

/// The least float above `t` (`f32::next_up`, which is newer than our MSRV).
#[inline(always)]
pub(super) fn next_float_up(t: f32) -> f32 {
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
pub(super) fn better(hit: &Hit, best: &Option<Hit>) -> bool {
    best.is_none_or(|b| hit.t < b.t || (hit.t == b.t && hit.slot < b.slot))
}

#[inline(always)]
fn group_hit(group: &TriangleGroup, ray: &Ray, limit: f32) -> Option<Hit> {
    match ray.kz {
        0 => group.intersect::<0>(ray, limit),
        1 => group.intersect::<1>(ray, limit),
        _ => group.intersect::<2>(ray, limit),
    }
}

/// Walks the BVH with the packet. `ANY`: stop each ray at its first hit (shadow rays).
fn traverse<const K: usize, const ANY: bool>(
    nodes: &[FlatNode],
    groups: &[TriangleGroup],
    rays: &[Ray],
    hits: &mut [Option<Hit>],
) {
    let count = LANES * K;
    debug_assert!(rays.len() == count && hits.len() == count);
    hits.fill(None);
    if nodes.is_empty() {
        return;
    }
    let lanes = Lanes::<K>::new(rays);
    let mut tmax: [Vec4; K] =
        std::array::from_fn(|k| Vec4::from_array(std::array::from_fn(|i| rays[LANES * k + i].tmax)));
    let mut live: u32 = if count == 32 { u32::MAX } else { (1 << count) - 1 };
    let mut stack: Stack<Entry, STACK_SIZE> =
        Stack::new(Entry { child: ChildRef::inner(0), mask: 0, t_near: 0.0 });
    let mut current = Entry { child: ChildRef::inner(0), mask: live, t_near: 0.0 };
    loop {
        let leaf_size = current.child.count();
        if leaf_size == 0 {
            let node = &nodes[current.child.index() as usize];
            let mask = current.mask & live;
            let (m0, t0) = lanes.enter(node, 0, &tmax, mask);
            let (m1, t1) = lanes.enter(node, 1, &tmax, mask);
            let [c0, c1] = node.children;
            match (m0 != 0, m1 != 0) {
                (true, true) => {
                    let (near, far) = if t0 <= t1 {
                        (Entry { child: c0, mask: m0, t_near: t0 }, Entry { child: c1, mask: m1, t_near: t1 })
                    } else {
                        (Entry { child: c1, mask: m1, t_near: t1 }, Entry { child: c0, mask: m0, t_near: t0 })
                    };
                    stack.push(far);
                    current = near;
                    continue;
                }
                (true, false) => {
                    current = Entry { child: c0, mask: m0, t_near: t0 };
                    continue;
                }
                (false, true) => {
                    current = Entry { child: c1, mask: m1, t_near: t1 };
                    continue;
                }
                (false, false) => {}
            }
        } else {
            let first = current.child.index() as usize;
            let leaf = &groups[first..first + leaf_size as usize];
            let mut mask = current.mask & live;
            while mask != 0 {
                let i = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let ray = &rays[i];
                let (k, lane) = (i / LANES, i % LANES);
                let mut limit = match hits[i] {
                    Some(h) => limit_after(h.t),
                    None => ray.tmax,
                };
                for group in leaf {
                    if let Some(hit) = group_hit(group, ray, limit) {
                        if better(&hit, &hits[i]) {
                            hits[i] = Some(hit);
                            limit = limit_after(hit.t);
                        }
                        if ANY {
                            break;
                        }
                    }
                }
                if let Some(h) = hits[i] {
                    if ANY {
                        live &= !(1 << i);
                    } else {
                        tmax[k][lane] = h.t;
                    }
                }
            }
            if live == 0 {
                return;
            }
        }
        let furthest = tmax.iter().fold(f32::NEG_INFINITY, |m, t| m.max(t.max_element()));
        loop {
            let Some(e) = stack.pop() else { return };
            if e.mask & live != 0 && e.t_near <= furthest {
                current = e;
                break;
            }
        }
    }
}

/// Rays per packet of the default width.
pub const PACKET: usize = LANES * 4;

/// The closest hit of every ray, traced in packets of [`PACKET`] consecutive rays (a shorter
/// tail one by one). Order the rays so neighbours are coherent (pixel blocks, one light).
pub fn closest_hits(nodes: &[FlatNode], groups: &[TriangleGroup], rays: &[Ray], hits: &mut [Option<Hit>]) {
    assert_eq!(rays.len(), hits.len(), "one hit slot per ray");
    let mut chunks = rays.chunks_exact(PACKET);
    let mut outs = hits.chunks_exact_mut(PACKET);
    for (r, h) in chunks.by_ref().zip(outs.by_ref()) {
        traverse::<4, false>(nodes, groups, r, h);
    }
    for (r, h) in chunks.remainder().iter().zip(outs.into_remainder()) {
        *h = super::traverse::closest_hit(nodes, groups, r);
    }
}

/// Whether each ray is blocked within its range, traced in packets like [`closest_hits`].
pub fn occluded(nodes: &[FlatNode], groups: &[TriangleGroup], rays: &[Ray], blocked: &mut [bool]) {
    assert_eq!(rays.len(), blocked.len(), "one answer per ray");
    let mut hits = [None; PACKET];
    let mut chunks = rays.chunks_exact(PACKET);
    let mut outs = blocked.chunks_exact_mut(PACKET);
    for (r, b) in chunks.by_ref().zip(outs.by_ref()) {
        traverse::<4, true>(nodes, groups, r, &mut hits);
        for (b, h) in b.iter_mut().zip(&hits) {
            *b = h.is_some();
        }
    }
    for (r, b) in chunks.remainder().iter().zip(outs.into_remainder()) {
        *b = super::traverse::occluded(nodes, groups, r);
    }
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
