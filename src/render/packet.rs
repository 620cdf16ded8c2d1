//! Coherent rays traced together: a packet of `4·K` rays (neighbouring camera rays, or shadow
//! rays of neighbouring points towards one light) walks the BVH once. Each node's two boxes are
//! tested against every ray of the packet with 4-wide operations (rays across the lanes), and a
//! leaf tests only the rays that entered it, with the single-ray four-triangle groups.
//! A packet of one direction (shadow rays towards a directional light) is also bounded as one
//! beam (`beam`): where the bounds show that all its rays enter a box, or none does, no ray is
//! tested, and its leaves are tested group by group across the rays.
//!
//! The answers are exactly those of tracing the rays one at a time (`traverse`): boxes are
//! tested conservatively (a ray may enter a box it misses, never miss one it enters), and the
//! closest hit is the least `(t, slot)`, which no visiting order changes. So the renderer may
//! group rays any way it likes (tiles, threads) without changing a byte.

use glam::{Mat4, Vec3A, Vec4};

use super::beam::{Beam, Verdict};
use super::ray::{better, limit_after, Hit, Ray};
use super::stack::Stack;
use super::traverse::{ChildRef, FlatNode, SLAB_FAR_SCALE, SLAB_NEAR_SCALE};
use super::triangles::{LaneShear, TriangleGroup};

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
    /// The packet as one beam, when every ray has the same direction.
    beam: Option<Beam>,
}

impl<const K: usize> Lanes<K> {
    fn new(rays: &[Ray]) -> Self {
        let (mut inv, mut scaled, mut tmin) = ([[Vec4::ZERO; K]; 3], [[Vec4::ZERO; K]; 3], [Vec4::ZERO; K]);
        for (k, four) in rays.chunks_exact(LANES).enumerate() {
            // A 4×4 transpose turns four rays' vectors into x, y and z rows.
            let rows = |v: [Vec3A; 4]| {
                let m =
                    Mat4::from_cols(v[0].extend(0.0), v[1].extend(0.0), v[2].extend(0.0), v[3].extend(0.0))
                        .transpose();
                [m.x_axis, m.y_axis, m.z_axis]
            };
            let inv_rows = rows(std::array::from_fn(|i| four[i].inv_direction));
            let scaled_rows = rows(std::array::from_fn(|i| four[i].origin_scaled));
            for axis in 0..3 {
                inv[axis][k] = inv_rows[axis];
                scaled[axis][k] = scaled_rows[axis];
            }
            tmin[k] = Vec4::new(four[0].tmin, four[1].tmin, four[2].tmin, four[3].tmin);
        }
        Self {
            inv,
            scaled,
            tmin,
            signs: rays.iter().all(|r| r.negative == rays[0].negative).then_some(rays[0].negative),
            beam: Beam::new(rays),
        }
    }

    /// Which rays (bits, limited to `mask`) enter each child of `node` before their `tmax`
    /// (bounded over the packet by `tmax_bounds`), and (with `with_nearest`) a lower bound on
    /// their entry distance per child. A ray may be counted in that does not enter (the answers
    /// come from the triangle tests), but none that does is left out.
    #[inline(always)]
    fn enter(
        &self,
        node: &FlatNode,
        tmax: &[Vec4; K],
        tmax_bounds: (f32, f32),
        mask: u32,
        with_nearest: bool,
    ) -> [(u32, f32); 2] {
        let Some(beam) = &self.beam else {
            return self.enter_rays(node, tmax, mask, with_nearest);
        };
        // Children the beam's bounds decide take no per-ray test; the others reuse its shared
        // `plane·inv` products.
        let (verdicts, p) = beam.classify(node, tmax_bounds.0, tmax_bounds.1);
        let mut out = [(0, f32::INFINITY); 2];
        for (c, (verdict, near_bound)) in verdicts.into_iter().enumerate() {
            out[c] = match verdict {
                Verdict::All => (mask, near_bound),
                Verdict::None => (0, f32::INFINITY),
                Verdict::Test => self.enter_child_of_beam(&p, c, tmax, mask, with_nearest),
            };
        }
        out
    }

    /// The per-ray test of child `c` for a beam, from the shared `plane·inv` products `p`
    /// ([`Beam::classify`]): the same values as [`Lanes::enter_rays`] computes.
    #[inline(always)]
    fn enter_child_of_beam(
        &self,
        p: &[Vec4; 3],
        c: usize,
        tmax: &[Vec4; K],
        mask: u32,
        with_nearest: bool,
    ) -> (u32, f32) {
        let splat = |lane: usize| [0, 1, 2].map(|axis| Vec4::splat(p[axis][lane]));
        let (near_plane, far_plane) = (splat(c), splat(c + 2));
        let (mut bits, mut nearest) = (0, Vec4::INFINITY);
        // `k` indexes several parallel lane arrays.
        #[allow(clippy::needless_range_loop)]
        for k in 0..K {
            if (mask >> (LANES * k)) & 0xF == 0 {
                continue;
            }
            let t = |plane: &[Vec4; 3], axis: usize| plane[axis] - self.scaled[axis][k];
            let near = t(&near_plane, 0).max(t(&near_plane, 1)).max(t(&near_plane, 2));
            let far = t(&far_plane, 0).min(t(&far_plane, 1)).min(t(&far_plane, 2));
            let near = (near * SLAB_NEAR_SCALE).max(self.tmin[k]);
            let far = (far * SLAB_FAR_SCALE).min(tmax[k]);
            let inside = near.cmple(far);
            bits |= inside.bitmask() << (LANES * k);
            if with_nearest {
                nearest = nearest.min(Vec4::select(inside, near, Vec4::INFINITY));
            }
        }
        (bits & mask, if with_nearest { nearest.min_element() } else { 0.0 })
    }

    /// [`Lanes::enter`] ray by ray, 4 lanes at a time.
    #[inline(always)]
    fn enter_rays(
        &self,
        node: &FlatNode,
        tmax: &[Vec4; K],
        mask: u32,
        with_nearest: bool,
    ) -> [(u32, f32); 2] {
        // Per child and axis, the lower and upper planes, splat across the lanes.
        let plane = |coord: Vec4, i: usize| Vec4::splat(coord[i]);
        let lo = [0, 1].map(|c| [plane(node.x, c), plane(node.y, c), plane(node.z, c)]);
        let hi = [2, 3].map(|c| [plane(node.x, c), plane(node.y, c), plane(node.z, c)]);
        // With every ray's direction signs equal, each axis's near and far planes are known
        // without a min/max per lane (the values are the same either way).
        let (near_plane, far_plane) = match self.signs {
            Some(negative) => {
                let pick = |c: usize, near: bool| -> [Vec4; 3] {
                    std::array::from_fn(|axis| if negative[axis] == near { hi[c][axis] } else { lo[c][axis] })
                };
                ([pick(0, true), pick(1, true)], [pick(0, false), pick(1, false)])
            }
            None => (lo, hi),
        };
        let mut bits = [0; 2];
        let mut nearest = [Vec4::INFINITY; 2];
        // `k` indexes several parallel lane arrays.
        #[allow(clippy::needless_range_loop)]
        for k in 0..K {
            if (mask >> (LANES * k)) & 0xF == 0 {
                continue;
            }
            let (inv, scaled) = ([0, 1, 2].map(|a| self.inv[a][k]), [0, 1, 2].map(|a| self.scaled[a][k]));
            for c in 0..2 {
                let t = |plane: &[Vec4; 3], axis: usize| plane[axis] * inv[axis] - scaled[axis];
                let (np, fp) = (&near_plane[c], &far_plane[c]);
                let (near, far) = if self.signs.is_some() {
                    (t(np, 0).max(t(np, 1)).max(t(np, 2)), t(fp, 0).min(t(fp, 1)).min(t(fp, 2)))
                } else {
                    let (x0, x1) = (t(np, 0), t(fp, 0));
                    let (y0, y1) = (t(np, 1), t(fp, 1));
                    let (z0, z1) = (t(np, 2), t(fp, 2));
                    (x0.min(x1).max(y0.min(y1)).max(z0.min(z1)), x0.max(x1).min(y0.max(y1)).min(z0.max(z1)))
                };
                // Scaling after the max/min gives the same values as scaling each axis (rounding
                // is monotonic), as the single-ray test does.
                let near = (near * SLAB_NEAR_SCALE).max(self.tmin[k]);
                let far = (far * SLAB_FAR_SCALE).min(tmax[k]);
                let inside = near.cmple(far);
                bits[c] |= inside.bitmask() << (LANES * k);
                if with_nearest {
                    nearest[c] = nearest[c].min(Vec4::select(inside, near, Vec4::INFINITY));
                }
            }
        }
        [0, 1].map(|c| (bits[c] & mask, if with_nearest { nearest[c].min_element() } else { 0.0 }))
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

/// Which rays of `mask` (bits) some triangle of `leaf` blocks, ray by ray through the groups.
#[inline(always)]
fn leaf_blocks_ray_by_ray(leaf: &[TriangleGroup], rays: &[Ray], mut mask: u32) -> u32 {
    let mut blocked = 0;
    while mask != 0 {
        let i = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        let ray = &rays[i];
        let occludes = match ray.kz {
            0 => leaf.iter().any(|group| group.occludes::<0>(ray, ray.tmax)),
            1 => leaf.iter().any(|group| group.occludes::<1>(ray, ray.tmax)),
            _ => leaf.iter().any(|group| group.occludes::<2>(ray, ray.tmax)),
        };
        if occludes {
            blocked |= 1 << i;
        }
    }
    blocked
}

/// Which rays of `mask` (bits) some triangle of `leaf` blocks, for rays of one direction (a
/// beam) with dominant axis `KZ`: group by group, each group tested against every ray still open.
#[inline(always)]
fn leaf_blocks<const KZ: usize>(leaf: &[TriangleGroup], rays: &[Ray], mut mask: u32) -> u32 {
    let mut blocked = 0;
    let shear = LaneShear::of(&rays[0]);
    for group in leaf {
        let mut open = mask;
        while open != 0 {
            let i = open.trailing_zeros() as usize;
            open &= open - 1;
            if group.occludes_sheared::<KZ>(&rays[i], &shear, rays[i].tmax) {
                blocked |= 1 << i;
            }
        }
        mask &= !blocked;
        if mask == 0 {
            break;
        }
    }
    blocked
}

#[inline(always)]
fn group_hit(group: &TriangleGroup, ray: &Ray, limit: f32) -> Option<Hit> {
    match ray.kz {
        0 => group.intersect::<0>(ray, limit),
        1 => group.intersect::<1>(ray, limit),
        _ => group.intersect::<2>(ray, limit),
    }
}

/// Walks the BVH with the packet, writing each ray's closest hit to `hits`; or with `ANY` (shadow
/// rays), stopping each ray at its first hit and leaving `hits` alone. Returns the rays still
/// unblocked (bits), which for `ANY` are the rays that see through.
fn traverse<const K: usize, const ANY: bool>(
    nodes: &[FlatNode],
    groups: &[TriangleGroup],
    rays: &[Ray],
    hits: &mut [Option<Hit>],
) -> u32 {
    let count = LANES * K;
    let all: u32 = if count == 32 { u32::MAX } else { (1 << count) - 1 };
    debug_assert!(rays.len() == count && (ANY || hits.len() == count));
    if !ANY {
        hits.fill(None);
    }
    if nodes.is_empty() {
        return all;
    }
    let lanes = Lanes::<K>::new(rays);
    let mut tmax: [Vec4; K] =
        std::array::from_fn(|k| Vec4::from_array(std::array::from_fn(|i| rays[LANES * k + i].tmax)));
    let bounds_of = |tmax: &[Vec4; K]| {
        tmax.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), t| {
            (lo.min(t.min_element()), hi.max(t.max_element()))
        })
    };
    let mut tmax_bounds = bounds_of(&tmax);
    let mut live = all;
    let mut stack: Stack<Entry, STACK_SIZE> =
        Stack::new(Entry { child: ChildRef::inner(0), mask: 0, t_near: 0.0 });
    let mut current = Entry { child: ChildRef::inner(0), mask: live, t_near: 0.0 };
    loop {
        let leaf_size = current.child.count();
        if leaf_size == 0 {
            let node = &nodes[current.child.index() as usize];
            let mask = current.mask & live;
            let [(m0, t0), (m1, t1)] = lanes.enter(node, &tmax, tmax_bounds, mask, !ANY);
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
            if ANY {
                live &= !match (lanes.beam.is_some(), rays[0].kz) {
                    (true, 0) => leaf_blocks::<0>(leaf, rays, mask),
                    (true, 1) => leaf_blocks::<1>(leaf, rays, mask),
                    (true, _) => leaf_blocks::<2>(leaf, rays, mask),
                    (false, _) => leaf_blocks_ray_by_ray(leaf, rays, mask),
                };
                mask = 0;
            }
            // Closest hits, ray by ray (`mask` is empty for shadow rays).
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
                    }
                }
                if let Some(h) = hits[i] {
                    tmax[k][lane] = h.t;
                }
            }
            if live == 0 {
                return 0;
            }
            if !ANY {
                tmax_bounds = bounds_of(&tmax);
            }
        }
        let furthest = tmax_bounds.1;
        loop {
            let Some(e) = stack.pop() else { return live };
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

/// Rays per shadow packet. Wider than [`PACKET`]: a beam's bounds cost the same for any width;
/// on the bundled avatar's shadow rays 32 measured 3 % faster than 16 on one thread (best of 40
/// passes, five interleaved runs).
pub const SHADOW_PACKET: usize = LANES * 8;

/// Whether each ray is blocked within its range, traced in packets of [`SHADOW_PACKET`]
/// consecutive rays (a shorter tail one by one), with the same answers as ray by ray.
pub fn occluded(nodes: &[FlatNode], groups: &[TriangleGroup], rays: &[Ray], blocked: &mut [bool]) {
    assert_eq!(rays.len(), blocked.len(), "one answer per ray");
    let mut chunks = rays.chunks_exact(SHADOW_PACKET);
    let mut outs = blocked.chunks_exact_mut(SHADOW_PACKET);
    for (r, b) in chunks.by_ref().zip(outs.by_ref()) {
        let unblocked = traverse::<{ SHADOW_PACKET / LANES }, true>(nodes, groups, r, &mut []);
        for (i, b) in b.iter_mut().enumerate() {
            *b = unblocked & (1 << i) == 0;
        }
    }
    for (r, b) in chunks.remainder().iter().zip(outs.into_remainder()) {
        *b = super::traverse::occluded(nodes, groups, r);
    }
}
