//! A packet of rays with one direction (shadow rays towards a directional light) bounded as one
//! beam: interval arithmetic over the rays' origins tells, per box, whether every ray enters it,
//! none does, or the rays must be tested one by one.

use glam::{Vec4, Vec4Swizzles};

use super::traverse::{FlatNode, Ray, SLAB_FAR_SCALE, SLAB_NEAR_SCALE};

/// Rays of one direction (shadow rays towards a directional light) bounded together: the range
/// of their `origin·inv` per axis and of their `tmin`. From these, interval arithmetic bounds
/// every ray's slab distances at once, so a node whose children all rays enter (the boxes around
/// the rays' own surface) or all rays miss needs no per-ray test.
///
/// The bounds hold for the per-ray values exactly as computed: with the product `plane·inv`
/// shared, `plane·inv − s` is monotonic in `s` under rounding, as are max, min and the scaling.
/// So "all enter" and "all miss" are what each ray's own test would say.
pub(super) struct Beam {
    inv: [Vec4; 3],
    /// Per axis the greatest `s = origin·inv` of the rays (splat): subtracted from `plane·inv`
    /// it gives the least slab distance ...
    s_greatest: [Vec4; 3],
    /// ... and the least `s` the greatest.
    s_least: [Vec4; 3],
    tmin_least: f32,
    tmin_greatest: f32,
    negative: [bool; 3],
}

/// Which rays of a packet enter a child box, as far as the beam bounds tell.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Verdict {
    All,
    None,
    Test,
}

impl Beam {
    pub(super) fn new(rays: &[Ray]) -> Option<Self> {
        let first = rays[0];
        if rays.iter().any(|r| r.inv_direction != first.inv_direction) {
            return None;
        }
        let (mut lo, mut hi) = (first.origin_scaled, first.origin_scaled);
        let (mut tmin_least, mut tmin_greatest) = (first.tmin, first.tmin);
        for r in rays {
            lo = lo.min(r.origin_scaled);
            hi = hi.max(r.origin_scaled);
            tmin_least = tmin_least.min(r.tmin);
            tmin_greatest = tmin_greatest.max(r.tmin);
        }
        if !(lo.is_finite() && hi.is_finite() && tmin_least.is_finite()) {
            return None;
        }
        let inv = first.inv_direction;
        Some(Self {
            inv: [Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z)],
            s_greatest: [Vec4::splat(hi.x), Vec4::splat(hi.y), Vec4::splat(hi.z)],
            s_least: [Vec4::splat(lo.x), Vec4::splat(lo.y), Vec4::splat(lo.z)],
            tmin_least,
            tmin_greatest,
            negative: first.negative,
        })
    }

    /// Per child of `node`: whether all rays enter it, none does, or it takes a per-ray test.
    /// `tmax_least`/`tmax_greatest` bound the rays' current `tmax`. Also a lower bound on the
    /// rays' entry distance per child.
    #[inline(always)]
    pub(super) fn classify(
        &self,
        node: &FlatNode,
        tmax_least: f32,
        tmax_greatest: f32,
    ) -> ([(Verdict, f32); 2], [Vec4; 3]) {
        let planes = |v: Vec4, negative: bool| if negative { v.zwxy() } else { v };
        let p = [
            planes(node.x, self.negative[0]) * self.inv[0],
            planes(node.y, self.negative[1]) * self.inv[1],
            planes(node.z, self.negative[2]) * self.inv[2],
        ];
        let least: [Vec4; 3] = std::array::from_fn(|a| p[a] - self.s_greatest[a]);
        let greatest: [Vec4; 3] = std::array::from_fn(|a| p[a] - self.s_least[a]);
        // Lanes 0, 1: near distances of the two children; lanes 2, 3: far distances.
        let near_least =
            (least[0].max(least[1]).max(least[2]) * SLAB_NEAR_SCALE).max(Vec4::splat(self.tmin_least));
        let near_greatest = (greatest[0].max(greatest[1]).max(greatest[2]) * SLAB_NEAR_SCALE)
            .max(Vec4::splat(self.tmin_greatest));
        let far_least = (least[0].min(least[1]).min(least[2]) * SLAB_FAR_SCALE).min(Vec4::splat(tmax_least));
        let far_greatest =
            (greatest[0].min(greatest[1]).min(greatest[2]) * SLAB_FAR_SCALE).min(Vec4::splat(tmax_greatest));
        let verdicts = [0, 1].map(|c| {
            let verdict = if near_least[c] > far_greatest[c + 2] {
                Verdict::None
            } else if near_greatest[c] <= far_least[c + 2] {
                Verdict::All
            } else {
                Verdict::Test
            };
            (verdict, near_least[c])
        });
        (verdicts, p)
    }
}
