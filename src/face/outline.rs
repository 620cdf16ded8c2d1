//! Along one search ray: where the face patch's visible outline is. The input is the ray's cuts
//! through the patch's front-facing triangles, each an interval of distance along the ray with the
//! depths at its ends and how the ray leaves the triangle; the answer is the outermost cut whose far
//! end is an occluding contour and is not hidden by another cut nearer the camera.

/// How the ray leaves a front-facing triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Exit {
    /// Into a back-facing triangle: the ray crosses the occluding contour here.
    Contour,
    /// Into another front-facing triangle or out of the patch: the surface goes on.
    Surface,
}

/// One triangle's cut by the ray: distances along it (pixels) and depths (metres) at entry and
/// exit, how it is left, and the caller's tag for the triangle and edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Cut {
    pub(crate) s_in_px: f32,
    pub(crate) s_out_px: f32,
    pub(crate) depth_in_m: f32,
    pub(crate) depth_out_m: f32,
    pub(crate) exit: Exit,
    pub(crate) tag: u32,
}

impl Cut {
    /// Depth at distance `s_px` (linear in between; the triangles are millimetres across).
    fn depth_at(&self, s_px: f32) -> f32 {
        let span = self.s_out_px - self.s_in_px;
        let t = if span > 0.0 { ((s_px - self.s_in_px) / span).clamp(0.0, 1.0) } else { 0.0 };
        self.depth_in_m + t * (self.depth_out_m - self.depth_in_m)
    }

    /// Whether this cut covers `s_px` in front of `depth_m` by more than `tolerance_m`.
    fn hides(&self, s_px: f32, depth_m: f32, tolerance_m: f32) -> bool {
        self.s_in_px < s_px && s_px < self.s_out_px && self.depth_at(s_px) < depth_m - tolerance_m
    }
}

/// The outermost visible contour crossing within `[min_px, max_px]`: its index in `cuts`. A
/// crossing is hidden when another cut covers it more than `tolerance_m` nearer the camera (the
/// tolerance absorbs a polygonal surface's overlaps at grazing angles). `order` is scratch.
pub(crate) fn outermost_visible(
    cuts: &[Cut],
    min_px: f32,
    max_px: f32,
    tolerance_m: f32,
    order: &mut Vec<u32>,
) -> Option<usize> {
    order.clear();
    order.extend(
        (0..cuts.len() as u32)
            .filter(|&i| cuts[i as usize].exit == Exit::Contour)
            .filter(|&i| (min_px..=max_px).contains(&cuts[i as usize].s_out_px)),
    );
    // Outermost first; ties by index so the answer does not depend on the sort.
    order.sort_unstable_by(|&a, &b| {
        cuts[b as usize].s_out_px.total_cmp(&cuts[a as usize].s_out_px).then(a.cmp(&b))
    });
    order.iter().map(|&i| i as usize).find(|&i| {
        let c = &cuts[i];
        !cuts.iter().any(|m| m.hides(c.s_out_px, c.depth_out_m, tolerance_m))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cut(s: (f32, f32), depth: (f32, f32), exit: Exit) -> Cut {
        Cut { s_in_px: s.0, s_out_px: s.1, depth_in_m: depth.0, depth_out_m: depth.1, exit, tag: 0 }
    }

    #[test]
    fn the_outermost_visible_contour_wins() {
        let mut order = Vec::new();
        let cuts = [
            cut((90.0, 100.0), (0.40, 0.41), Exit::Contour),
            cut((95.0, 110.0), (0.45, 0.46), Exit::Contour),
            cut((100.0, 104.0), (0.41, 0.42), Exit::Surface),
        ];
        assert_eq!(outermost_visible(&cuts, 80.0, 200.0, 1e-3, &mut order), Some(1));
        // Beyond the reach: the next one in.
        assert_eq!(outermost_visible(&cuts, 80.0, 105.0, 1e-3, &mut order), Some(0));
        // Before the start: nothing.
        assert_eq!(outermost_visible(&cuts, 111.0, 200.0, 1e-3, &mut order), None);
    }

    #[test]
    fn a_contour_behind_nearer_surface_is_skipped() {
        let mut order = Vec::new();
        // The far cheek's contour at 105 lies behind the near cheek (0.40 m) covering 90–120,
        // which ends in the surface (out of the patch): no visible contour but the inner one.
        let cuts = [
            cut((100.0, 105.0), (0.45, 0.46), Exit::Contour),
            cut((90.0, 120.0), (0.40, 0.40), Exit::Surface),
            cut((80.0, 92.0), (0.38, 0.385), Exit::Contour),
        ];
        assert_eq!(outermost_visible(&cuts, 85.0, 200.0, 1e-3, &mut order), Some(2));
        // Within the tolerance a cover does not hide (grazing overlaps of one surface).
        let grazing = [
            cut((100.0, 105.0), (0.4005, 0.4005), Exit::Contour),
            cut((90.0, 106.0), (0.40, 0.40), Exit::Surface),
        ];
        assert_eq!(outermost_visible(&grazing, 85.0, 200.0, 1e-3, &mut order), Some(0));
    }

    #[test]
    fn surface_exits_are_never_the_outline() {
        let mut order = Vec::new();
        let cuts = [cut((90.0, 100.0), (0.40, 0.41), Exit::Surface)];
        assert_eq!(outermost_visible(&cuts, 80.0, 200.0, 1e-3, &mut order), None);
    }
}
