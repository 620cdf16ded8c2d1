//! Jaw points 0–16: `anchored` keeps them on their surface anchors; `silhouette` slides them to the
//! visible outline of the posed head, where real detectors put them.
//!
//! Silhouette rule: the outermost visible occluding contour. Each jaw point j searches along a ray
//! in the image, from the projected face centre c through its projected anchor. The face patch
//! (`face/patch.rs`: the lower face between the ears, chosen once) is morphed, warped, posed and
//! projected, and the ray cuts its front-facing triangles (`face/outline.rs`). A cut that leaves
//! its triangle into a back-facing one crosses the occluding contour there; the jaw point is the
//! outermost such crossing with no other cut over it in front or less than a tolerance behind (the
//! same surface running on past a fold), searched from [`MARGIN_PX`] inside the anchor out to
//! [`REACH`] times its distance from c. So on the far side of a turned
//! head the point goes past the hidden anchor to the cheek's outline, at the chin to the chin's
//! edge in front of the neck; where the face runs on without an outline (under a chin tipped up,
//! round the near cheek of a turned head towards the ear) the anchor is kept. The `outline`
//! contour takes, there, where the face ends as annotators draw it: a crossing of the patch's
//! back border (the skin beyond it lies too deep, running on to the ear) counts as an outline.
//!
//! Every point stays on its own ray from c, so while the anchors' directions turn one way round c
//! the jaw line cannot fold over itself, and a contour crossing of a triangle mesh moves
//! continuously with the pose, so the points glide. Rejected: a soft arg-min over contour vertices
//! (|n·v| < 0.2) in fixed wedges round each anchor — at 30° yaw its points lay up to 43 px off their
//! rays, bunched near the mouth corner and behind the cheek, and frontal ones 2–4 px inside the
//! rendered outline.

use std::cell::RefCell;

use glam::{Affine3A, Vec2, Vec3, Vec3A};

use crate::blendshape::Weights;
use crate::camera::Camera;

use super::outline::{outermost_visible, Cut, Exit};
use super::patch::{FacePatch, BORDER};
use crate::landmark_model::IdentityWarp;

/// Where the jaw points 0–16 go.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Contour {
    /// On their surface anchors.
    #[default]
    Anchored,
    /// On the visible outline of the posed head.
    Silhouette,
    /// On the outline of the face as iBUG 300-W annotates the jaw, spread evenly along it. The
    /// outline is the silhouette's, except that where the face runs on round the near cheek of a
    /// turned head the point goes out to where the face ends in front of the ear (the face patch's
    /// back border, a quarter of the face's depth behind the jaw line's ends) instead of keeping
    /// its anchor. Points 0, 8 and 16 stay; 1–7 and 9–15 move along the line through all 17 to
    /// equal steps of its length (see [`spread_evenly`]).
    Outline,
}

/// Moves jaw points 1–7 and 9–15 along the polyline through all 17 to equal arc-length steps
/// between 0, 8 and 16 (which stay). On a turned head the silhouette's points bunch where their
/// rays from the face centre meet the outline obliquely (the far cheek); annotators, and dlib
/// after them, space the jaw points evenly along what is visible.
#[must_use]
pub fn spread_evenly(points: &[Vec2; 17]) -> [Vec2; 17] {
    let mut spread = *points;
    for (first, last) in [(0, 8), (8, 16)] {
        let line = &points[first..=last];
        let mut along = [0.0f32; 9];
        for k in 1..9 {
            along[k] = along[k - 1] + line[k].distance(line[k - 1]);
        }
        if along[8] <= 0.0 || !along[8].is_finite() {
            continue;
        }
        for (step, slot) in spread[first + 1..last].iter_mut().enumerate() {
            let wanted = along[8] * (step + 1) as f32 / 8.0;
            let k = (1..9).find(|&k| along[k] >= wanted).unwrap_or(8);
            let length = along[k] - along[k - 1];
            let t = if length > 0.0 { (wanted - along[k - 1]) / length } else { 0.0 };
            *slot = line[k - 1].lerp(line[k], t);
        }
    }
    spread
}

/// An outline found more than this far inside the anchor (pixels, along the ray) is not taken.
pub const MARGIN_PX: f32 = 3.0;

/// An outline further out than this multiple of the anchor's distance from the centre is not taken.
pub const REACH: f32 = 1.6;

// The rays run this far (pixels) to one side of the true ones: a ray exactly through mesh vertices
// (the mid-plane seam under a frontal chin) would leave the mesh at a vertex, where the triangle it
// leaves by is ambiguous; 1e-3 px is 30 f32 steps at 300 px, so crossings still order exactly.
const NUDGE_PX: f32 = 1e-3;

/// How far either side of a vertex (in pseudo-angle) its place among the sorted rays is counted:
/// four nudges at 10 px from the face centre (the pseudo-angle turns at most √2 per unit of
/// perpendicular offset over the L1 distance); every search window lies further out.
const NEAR_RAY: f32 = 4.0 * NUDGE_PX / 10.0;

/// Per-thread buffers of one sample (the patch has a few thousand vertices).
#[derive(Default)]
struct Scratch {
    positions: Vec<Vec3>,
    pixels: Vec<Vec2>,
    depths: Vec<f32>,
    bins: Vec<[u8; 2]>,
    cuts: [Vec<Cut>; 17],
    order: Vec<u32>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// A monotone stand-in for the angle of `v` from `axis` in (−2, 2] (the "diamond angle": no
/// trigonometry), the cut at −axis.
fn pseudo_angle(axis: Vec2, v: Vec2) -> f32 {
    let (a, b) = (axis.dot(v), axis.perp_dot(v));
    let sum = a.abs() + b.abs();
    if sum == 0.0 {
        return 0.0;
    }
    if a >= 0.0 {
        b / sum
    } else if b >= 0.0 {
        2.0 - b / sum
    } else {
        -2.0 - b / sum
    }
}

/// The pixel of camera-space point `(x, y, z)` in front of the camera (`z < 0`).
fn pixel_of(camera: &Camera, x: f32, y: f32, z: f32) -> Vec2 {
    let inv = -1.0 / z;
    Vec2::new(
        camera.principal_px.x + camera.focal_px * x * inv,
        camera.principal_px.y - camera.focal_px * y * inv,
    )
}

/// Each point's pixel (NaN behind the camera) and depth in front of it: scalar arithmetic, the
/// same as `Affine3A::transform_point3a` then [`Camera`]'s projection term by term (so the same
/// bits), in a loop over plain arrays that the compiler runs four vertices at a time (one vertex
/// per `Vec3A` transform, pushed onto three vectors, was a quarter of the sample).
fn project_all(
    points: &[Vec3],
    camera_from_model: &Affine3A,
    camera: &Camera,
    pixels: &mut Vec<Vec2>,
    depths: &mut Vec<f32>,
) {
    let [x_axis, y_axis, z_axis] = [
        camera_from_model.matrix3.x_axis,
        camera_from_model.matrix3.y_axis,
        camera_from_model.matrix3.z_axis,
    ];
    let t = camera_from_model.translation;
    pixels.resize(points.len(), Vec2::ZERO);
    depths.resize(points.len(), 0.0);
    for ((p, pixel), depth) in points.iter().zip(pixels.iter_mut()).zip(depths.iter_mut()) {
        let qx = x_axis.x * p.x + y_axis.x * p.y + z_axis.x * p.z + t.x;
        let qy = x_axis.y * p.x + y_axis.y * p.y + z_axis.y * p.z + t.y;
        let qz = x_axis.z * p.x + y_axis.z * p.y + z_axis.z * p.z + t.z;
        *pixel = if qz < 0.0 { pixel_of(camera, qx, qy, qz) } else { Vec2::NAN };
        *depth = -qz;
    }
}

impl FacePatch {
    /// Triangles of the patch in jaw point `j`'s sector.
    pub(crate) fn len_of(&self, j: usize) -> usize {
        self.per_sector[j] as usize
    }

    /// The silhouette jaw points in pixels, and for each the mesh vertex nearest its outline
    /// crossing (`None` where the anchor is kept). With `to_back_border` a crossing of the patch's
    /// back border counts as an outline (the [`Contour::Outline`] rule).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn silhouette(
        &self,
        weights: &Weights,
        warp: Option<&IdentityWarp>,
        world_from_model: &Affine3A,
        camera: &Camera,
        camera_from_world: &Affine3A,
        anchors_px: &[Vec2; 68],
        to_back_border: bool,
    ) -> ([Vec2; 17], [Option<u32>; 17]) {
        let mut points = *anchors_px.first_chunk::<17>().expect("68 ≥ 17");
        let mut chosen = [None; 17];
        let camera_from_model = *camera_from_world * *world_from_model;
        let warped = |p: Vec3| warp.map_or(p, |w| w.apply(p));
        let centre = camera_from_model.transform_point3a(Vec3A::from(warped(self.centre)));
        if centre.z >= 0.0 || self.triangles.is_empty() {
            return (points, chosen);
        }
        let c = pixel_of(camera, centre.x, centre.y, centre.z);
        let rays: [Vec2; 17] = std::array::from_fn(|j| (anchors_px[j] - c).normalize_or_zero());
        let axis = if rays[8] == Vec2::ZERO { Vec2::Y } else { rays[8] };
        // Rays sorted by angle about c, so the rays through a triangle are a run of this order.
        let mut order: [(f32, usize); 17] = std::array::from_fn(|j| (pseudo_angle(axis, rays[j]), j));
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let sorted_angles: [f32; 17] = order.map(|o| o.0);
        SCRATCH.with_borrow_mut(|scratch| {
            let Scratch { positions, pixels, depths, bins, cuts, order: by_distance } = scratch;
            self.morph_into(weights, positions);
            if let Some(w) = warp {
                w.apply_all(positions);
            }
            project_all(positions, &camera_from_model, camera, pixels, depths);
            // Each vertex's place among the sorted rays: a triangle whose corners share a place lies
            // between two neighbouring rays and crosses none (the cheap test most triangles stop at).
            bins.clear();
            bins.extend(pixels.iter().map(|&p| {
                let angle = pseudo_angle(axis, p - c);
                // A branch-free count, not bisection: the whole sample went from 92 to 50 µs. The
                // sum in u32 keeps the compiler's 4-wide compares in their lanes (u8 packed each).
                // Counted a hair either side of the vertex, so that a corner within the nudge of a
                // ray (on the other side of the nudged ray the crossing test below uses, perhaps)
                // has its triangles tested against that ray: passing over a triangle the ray
                // enters lost the outline behind it.
                let (below, above) = (angle - NEAR_RAY, angle + NEAR_RAY);
                let lower = sorted_angles.iter().map(|&a| u32::from(a < below)).sum::<u32>();
                let upper = sorted_angles.iter().map(|&a| u32::from(a < above)).sum::<u32>();
                [lower as u8, upper as u8]
            }));
            for ray_cuts in cuts.iter_mut() {
                ray_cuts.clear();
            }
            // Counter-clockwise seen from outside is clockwise in y-down pixels when it faces us.
            let faces_camera = |t: &[u32; 3]| {
                let [a, b, d] = t.map(|v| pixels[v as usize]);
                (b - a).perp_dot(d - a) < 0.0
            };
            for (i, t) in self.triangles.iter().enumerate() {
                let [b0, b1, b2] = t.map(|v| bins[v as usize]);
                let first = b0[0].min(b1[0]).min(b2[0]) as usize;
                let last = b0[1].max(b1[1]).max(b2[1]) as usize;
                if first == last {
                    continue;
                }
                let p = t.map(|v| pixels[v as usize] - c);
                if !p.iter().all(|q| q.is_finite()) || !faces_camera(t) {
                    continue;
                }
                let d = t.map(|v| depths[v as usize]);
                for &(_, j) in &order[first..last] {
                    let u = rays[j];
                    let h = p.map(|q| u.perp_dot(q) - NUDGE_PX);
                    // Two of the three edges change sign (no corner is on the nudged ray).
                    let mut ends = [(0.0f32, 0.0f32, 0usize); 2];
                    let mut n = 0;
                    for k in 0..3 {
                        let (ha, hb) = (h[k], h[(k + 1) % 3]);
                        if (ha >= 0.0) != (hb >= 0.0) && n < 2 {
                            let along = ha / (ha - hb);
                            let s_px = u.dot(p[k].lerp(p[(k + 1) % 3], along));
                            ends[n] = (s_px, d[k] + along * (d[(k + 1) % 3] - d[k]), k);
                            n += 1;
                        }
                    }
                    if n < 2 {
                        continue;
                    }
                    let (entry, exit) =
                        if ends[0].0 <= ends[1].0 { (ends[0], ends[1]) } else { (ends[1], ends[0]) };
                    let across = self.neighbours[i][exit.2];
                    let contour = if across == BORDER {
                        to_back_border && self.back_border[i] & (1 << exit.2) != 0
                    } else {
                        !faces_camera(&self.triangles[across as usize])
                    };
                    cuts[j].push(Cut {
                        s_in_px: entry.0,
                        s_out_px: exit.0,
                        depth_in_m: entry.1,
                        depth_out_m: exit.1,
                        exit: if contour { Exit::Contour } else { Exit::Surface },
                        tag: 3 * i as u32 + exit.2 as u32,
                    });
                }
            }
            for j in 0..17 {
                let s_anchor = (anchors_px[j] - c).length();
                let found = outermost_visible(
                    &cuts[j],
                    s_anchor - MARGIN_PX,
                    REACH * s_anchor,
                    self.tolerance_m,
                    by_distance,
                );
                let Some(k) = found else { continue };
                let cut = cuts[j][k];
                let point = c + rays[j] * cut.s_out_px;
                points[j] = point;
                let (i, edge) = ((cut.tag / 3) as usize, (cut.tag % 3) as usize);
                let (a, b) = (self.triangles[i][edge], self.triangles[i][(edge + 1) % 3]);
                let nearer = if pixels[a as usize].distance(point) <= pixels[b as usize].distance(point) {
                    a
                } else {
                    b
                };
                chosen[j] = Some(self.vertex[nearer as usize]);
            }
        });
        (points, chosen)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spreading_keeps_the_ends_and_the_line_and_makes_the_steps_equal() {
        // Bunched towards 8 on one side, towards 16 on the other (along another direction).
        let points: [Vec2; 17] = std::array::from_fn(|j| {
            if j <= 8 {
                Vec2::new(100.0 * (j as f32 / 8.0).powi(3), 0.0)
            } else {
                Vec2::new(100.0, 0.0) + Vec2::new(30.0, 40.0) * ((j - 8) as f32 / 8.0).sqrt()
            }
        });
        let spread = spread_evenly(&points);
        for j in [0, 8, 16] {
            assert_eq!(spread[j], points[j]);
        }
        for (j, p) in spread.iter().enumerate() {
            let want = if j <= 8 {
                Vec2::new(12.5 * j as f32, 0.0)
            } else {
                Vec2::new(100.0, 0.0) + Vec2::new(30.0, 40.0) * ((j - 8) as f32 / 8.0)
            };
            assert!((*p - want).length() < 1e-3, "{j}: {p}");
        }
        // Identity when already even.
        let even: [Vec2; 17] = std::array::from_fn(|j| Vec2::new(j as f32 * 3.0, 0.0));
        assert!(spread_evenly(&even).iter().zip(&even).all(|(a, b)| a.distance(*b) < 1e-4));
    }

    #[test]
    fn pseudo_angle_is_monotone_and_cut_opposite_the_axis() {
        let axis = Vec2::Y;
        let values: Vec<f32> = (-179..=179)
            .map(|d: i32| {
                let a = (d as f32).to_radians();
                pseudo_angle(axis, Vec2::new(-a.sin(), a.cos()) * 3.0)
            })
            .collect();
        assert!(values.windows(2).all(|w| w[0] < w[1]), "monotone from −179° to 179°");
        assert!(values[0] > -2.0 && values[values.len() - 1] <= 2.0);
        assert_eq!(pseudo_angle(axis, Vec2::ZERO), 0.0);
    }
}
