//! Our own single-ray traversal over obvhs-built BVH2 nodes: each flat node holds both children's
//! boxes (one fetch tests two boxes), children are visited near-first, the stack spills to the
//! heap rather than overwrite (`stack`), and triangles are tested four at a time (`triangles`);
//! the ray, its hit and the tie-breaking float helpers are in `ray`.
//! Coherent rays go faster in packets (`packet`), with the same answers.
//!
//! Measured per CPU-second on the bundled avatar (31k triangles, 56 % of rays hitting): 8.3 M
//! primary rays/s against 5.3 M for `Bvh2::ray_traverse` with the same triangle test. A 4-wide
//! collapse of the same tree was tried and was 25 % slower (the child sort cost more than the
//! halved node visits saved), as was a branch-free near/far selection (−15 %).

use std::ops::ControlFlow;

use glam::{Vec3A, Vec4, Vec4Swizzles};

use super::ray::{better, limit_after};
use super::stack::Stack;

pub use super::ray::{Hit, Ray};
pub use super::triangles::{intersect_any_axis, TriangleGroup, TrianglePositions};

/// A reference to a child: an inner flat node (`count == 0`) or a leaf of `count` (≤ 15)
/// triangle groups starting at a group index, packed as `count << 28 | index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChildRef(u32);

impl ChildRef {
    /// Largest leaf size the packing holds.
    pub const MAX_LEAF: u32 = 15;
    /// Largest node or slot index the packing holds.
    pub const MAX_INDEX: u32 = (1 << 28) - 1;

    /// An inner node.
    #[must_use]
    pub fn inner(index: u32) -> Self {
        debug_assert!(index <= Self::MAX_INDEX);
        Self(index)
    }

    /// A leaf of `count` triangle groups from group `first`.
    #[must_use]
    pub fn leaf(first: u32, count: u32) -> Self {
        debug_assert!(first <= Self::MAX_INDEX && (1..=Self::MAX_LEAF).contains(&count));
        Self(count << 28 | first)
    }

    /// 0 for an inner node, else the leaf's group count.
    #[inline(always)]
    #[must_use]
    pub fn count(self) -> u32 {
        self.0 >> 28
    }

    /// The inner node's index, or the leaf's first group.
    #[inline(always)]
    #[must_use]
    pub fn index(self) -> u32 {
        self.0 & Self::MAX_INDEX
    }
}

/// `(lo, hi)` grown by about two ulps of its coordinates, so a ray lying exactly in a face's
/// plane (a zero direction component, the origin on the plane) still enters; an empty box
/// (`lo > hi`) stays empty.
#[must_use]
pub(super) fn padded((lo, hi): (Vec3A, Vec3A)) -> (Vec3A, Vec3A) {
    if lo.cmpgt(hi).any() {
        return (lo, hi);
    }
    let pad = lo.abs().max(hi.abs()) * (2.0 * f32::EPSILON) + Vec3A::splat(f32::MIN_POSITIVE);
    (lo - pad, hi + pad)
}

/// Both children's boxes of one BVH2 inner node, structure-of-arrays so one 4-wide operation
/// per axis tests both: `x = (min0.x, min1.x, max0.x, max1.x)`, likewise `y`, `z`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct FlatNode {
    pub(super) x: Vec4,
    pub(super) y: Vec4,
    pub(super) z: Vec4,
    pub(super) children: [ChildRef; 2],
}

impl FlatNode {
    /// A node from the two children's `(min, max)` boxes and references.
    #[must_use]
    pub fn new(boxes: [(Vec3A, Vec3A); 2], children: [ChildRef; 2]) -> Self {
        let [(a0, a1), (b0, b1)] = boxes;
        Self {
            x: Vec4::new(a0.x, b0.x, a1.x, b1.x),
            y: Vec4::new(a0.y, b0.y, a1.y, b1.y),
            z: Vec4::new(a0.z, b0.z, a1.z, b1.z),
            children,
        }
    }

    /// A box no ray enters (the second child of a single-leaf tree).
    pub const EMPTY_BOX: (Vec3A, Vec3A) = (Vec3A::splat(f32::MAX), Vec3A::splat(f32::MIN));

    /// Re-points child `slot`.
    pub fn set_child(&mut self, slot: usize, child: ChildRef) {
        self.children[slot] = child;
    }

    /// The children's references.
    #[must_use]
    pub fn children(&self) -> [ChildRef; 2] {
        self.children
    }

    /// Child `slot`'s box.
    #[cfg(test)]
    #[must_use]
    pub fn child_box(&self, slot: usize) -> (Vec3A, Vec3A) {
        (
            Vec3A::new(self.x[slot], self.y[slot], self.z[slot]),
            Vec3A::new(self.x[slot + 2], self.y[slot + 2], self.z[slot + 2]),
        )
    }

    /// The box enclosing both children.
    #[must_use]
    pub fn union_box(&self) -> (Vec3A, Vec3A) {
        let lo = Vec3A::new(self.x.x.min(self.x.y), self.y.x.min(self.y.y), self.z.x.min(self.z.y));
        let hi = Vec3A::new(self.x.z.max(self.x.w), self.y.z.max(self.y.w), self.z.z.max(self.z.w));
        (lo, hi)
    }
}

#[derive(Clone, Copy)]
struct Entry {
    child: ChildRef,
    t_near: f32,
}

/// Entries the stack holds in place; the bundled avatar's tree is about 20 deep.
const STACK_SIZE: usize = 40;

#[inline(always)]
fn planes(v: Vec4, negative: bool) -> Vec4 {
    if negative {
        v.zwxy()
    } else {
        v
    }
}

/// Slab distances are scaled by these (1 ∓ 2γ₃, Pharr, Jakob, Humphreys, PBR 4th ed. §6.8) so a
/// box is never missed by rounding: a ray's answer then does not depend on the order boxes are
/// visited in, and packets (`packet`) find exactly what single rays find.
pub(super) const SLAB_NEAR_SCALE: f32 = 1.0 - 2.0 * GAMMA_3;
pub(super) const SLAB_FAR_SCALE: f32 = 1.0 + 2.0 * GAMMA_3;
const GAMMA_3: f32 = 3.0 * (f32::EPSILON / 2.0) / (1.0 - 3.0 * (f32::EPSILON / 2.0));

/// Entry distances of both children (∞ when missed).
#[inline(always)]
fn slab2(node: &FlatNode, ray: &Ray, tmax: f32) -> (f32, f32) {
    let inv = ray.inv_direction;
    let o = ray.origin_scaled;
    let tx = planes(node.x, ray.negative[0]) * inv.x - Vec4::splat(o.x);
    let ty = planes(node.y, ray.negative[1]) * inv.y - Vec4::splat(o.y);
    let tz = planes(node.z, ray.negative[2]) * inv.z - Vec4::splat(o.z);
    // Lanes 0, 1 are the near planes of the two children, lanes 2, 3 their far planes.
    let near = (tx.max(ty).max(tz) * SLAB_NEAR_SCALE).max(Vec4::splat(ray.tmin));
    let far = (tx.min(ty).min(tz) * SLAB_FAR_SCALE).min(Vec4::splat(tmax));
    let t0 = if near.x <= far.z { near.x } else { f32::INFINITY };
    let t1 = if near.y <= far.w { near.y } else { f32::INFINITY };
    (t0, t1)
}

/// Walks the tree with `ray`, near child first, handing each leaf it enters to `visit_leaf`
/// with the current `tmax` (which the visitor lowers as it finds hits); a `Break` ends the walk.
#[inline(always)]
fn traverse(
    nodes: &[FlatNode],
    groups: &[TriangleGroup],
    ray: &Ray,
    mut visit_leaf: impl FnMut(&[TriangleGroup], &mut f32) -> ControlFlow<()>,
) -> ControlFlow<()> {
    if nodes.is_empty() {
        return ControlFlow::Continue(());
    }
    let mut stack: Stack<Entry, STACK_SIZE> = Stack::new(Entry { child: ChildRef(0), t_near: 0.0 });
    let mut tmax = ray.tmax;
    let mut current = ChildRef::inner(0);
    loop {
        let count = current.count();
        if count == 0 {
            let node = &nodes[current.index() as usize];
            let (t0, t1) = slab2(node, ray, tmax);
            let [c0, c1] = node.children;
            match (t0 < f32::INFINITY, t1 < f32::INFINITY) {
                (true, true) => {
                    let (near, far, t_far) = if t0 <= t1 { (c0, c1, t1) } else { (c1, c0, t0) };
                    stack.push(Entry { child: far, t_near: t_far });
                    current = near;
                    continue;
                }
                (true, false) => {
                    current = c0;
                    continue;
                }
                (false, true) => {
                    current = c1;
                    continue;
                }
                (false, false) => {}
            }
        } else {
            let first = current.index() as usize;
            visit_leaf(&groups[first..first + count as usize], &mut tmax)?;
        }
        loop {
            let Some(e) = stack.pop() else { return ControlFlow::Continue(()) };
            if e.t_near <= tmax {
                current = e.child;
                break;
            }
        }
    }
}

/// The closest hit (least `(t, slot)`) for a ray whose dominant axis is `KZ`.
#[inline(always)]
fn closest<const KZ: usize>(nodes: &[FlatNode], groups: &[TriangleGroup], ray: &Ray) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    // Triangle hits must stay below this: just above the best `t`, so ties go to the lower slot.
    let mut limit = ray.tmax;
    let _ = traverse(nodes, groups, ray, |leaf, tmax| {
        for group in leaf {
            if let Some(hit) = group.intersect::<KZ>(ray, limit) {
                if better(&hit, &best) {
                    best = Some(hit);
                    *tmax = hit.t;
                    limit = limit_after(hit.t);
                }
            }
        }
        ControlFlow::Continue(())
    });
    best
}

/// Whether anything blocks a ray whose dominant axis is `KZ`, stopping at the first hit.
#[inline(always)]
fn blocked<const KZ: usize>(nodes: &[FlatNode], groups: &[TriangleGroup], ray: &Ray) -> bool {
    traverse(nodes, groups, ray, |leaf, _| {
        if leaf.iter().any(|group| group.occludes::<KZ>(ray, ray.tmax)) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .is_break()
}

/// The closest hit of `ray`.
#[must_use]
pub fn closest_hit(nodes: &[FlatNode], groups: &[TriangleGroup], ray: &Ray) -> Option<Hit> {
    match ray.kz {
        0 => closest::<0>(nodes, groups, ray),
        1 => closest::<1>(nodes, groups, ray),
        _ => closest::<2>(nodes, groups, ray),
    }
}

/// Whether anything lies on `ray` between `tmin` and `tmax`.
#[must_use]
pub fn occluded(nodes: &[FlatNode], groups: &[TriangleGroup], ray: &Ray) -> bool {
    match ray.kz {
        0 => blocked::<0>(nodes, groups, ray),
        1 => blocked::<1>(nodes, groups, ray),
        _ => blocked::<2>(nodes, groups, ray),
    }
}
