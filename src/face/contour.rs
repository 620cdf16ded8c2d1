//! Jaw points 0–16: `anchored` keeps them on their surface anchors; `silhouette` slides them to the
//! visible outline of the posed head, where real detectors put them.
//!
//! Silhouette method. At load, each jaw point gets a ring of candidate vertices: the face-surface
//! vertices in a narrow wedge around the anchor's direction from the face centre (angle in the
//! frontal xy plane), within a depth window in front of the ears and a radial window that leaves
//! out eyes and teeth, with outward-facing normals. Per sample the candidates are morphed (their
//! own linear basis, positions and normals), warped, posed and projected. The occluding contour is
//! where the normal is perpendicular to the view ray: candidates with |cos| < [`CONTOUR_COS`]
//! count, and the jaw point is the innermost of them along the image direction from the face
//! centre through the anchor, no further in than [`MARGIN_PX`] inside the anchor — the first
//! outline met walking out from the face, so the chin stops at the chin, not at the neck's edge
//! further out. A soft arg-min (temperature [`SOFTNESS_PX`]), weighted by how close to
//! perpendicular each candidate is, makes the point glide with the pose instead of hopping.

use glam::{Affine3A, Vec2, Vec3, Vec3A};

use crate::blendshape::{Blendshape, Weights};
use crate::camera::Camera;

use super::identity::IdentityWarp;
use super::model::MeshBasis;

/// Where the jaw points 0–16 go.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Contour {
    /// On their surface anchors.
    #[default]
    Anchored,
    /// On the visible outline of the posed head.
    Silhouette,
}

/// Temperature of the soft arg-min along the search direction, in pixels: contour candidates
/// within a pixel or so of the innermost one share the point.
pub const SOFTNESS_PX: f32 = 0.5;

/// A candidate is on the occluding contour when |cos(normal, view ray)| < this (about 11°); its
/// weight falls linearly to 0 at the band's edge.
pub const CONTOUR_COS: f32 = 0.2;

/// Softness of the inner limit, pixels (steeper than [`SOFTNESS_PX`]).
pub const INSIDE_SOFTNESS_PX: f32 = 0.2;

/// Contour candidates up to this far inside the anchor (along the search direction) still count.
pub const MARGIN_PX: f32 = 3.0;

const NO_SLOT: u16 = u16::MAX;
// Bounds the per-sample cost whatever the mesh density: 17 × 192 candidates at ~30 ns each
// (morph, pose, project) is ≤ 100 µs, twice the 5k samples/s target.
const MAX_PER_RING: usize = 192;

/// The candidate rings of the 17 jaw points.
#[derive(Clone, Debug)]
pub(crate) struct Rings {
    /// The face centre the directions are measured from (model space).
    pub(crate) centre: Vec3,
    /// Candidates of jaw point j are `start[j]..start[j + 1]`.
    start: [u32; 18],
    /// Mesh vertex index of each candidate.
    pub(crate) vertex: Vec<u32>,
    base: Vec<Vec3>,
    base_normal: Vec<Vec3>,
    slot_of: [u16; Blendshape::COUNT],
    deltas: Vec<Vec<Vec3>>,
    normal_deltas: Vec<Vec<Vec3>>,
}

fn angle_about(p: Vec3, c: Vec3) -> f32 {
    (p.y - c.y).atan2(p.x - c.x)
}

fn angle_gap(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    d.min(std::f32::consts::TAU - d)
}

impl Rings {
    /// The face centre: on the mid-plane at the nose tip's height, at the depth of the jaw ends.
    pub(crate) fn centre_of(anchors: &[Vec3; 68]) -> Vec3 {
        let mid_x = 0.5 * (anchors[0].x + anchors[16].x);
        Vec3::new(mid_x, anchors[30].y, 0.5 * (anchors[0].z + anchors[16].z))
    }

    /// Chooses each jaw point's candidate vertices on the neutral mesh.
    pub(crate) fn select(anchors: &[Vec3; 68], mesh: &MeshBasis) -> Self {
        let centre = Self::centre_of(anchors);
        let depth = (anchors[30].z - centre.z).abs().max(1e-3);
        let angles: Vec<f32> = (0..17).map(|j| angle_about(anchors[j], centre)).collect();
        let mut rings = Rings {
            centre,
            start: [0; 18],
            vertex: Vec::new(),
            base: Vec::new(),
            base_normal: Vec::new(),
            slot_of: [NO_SLOT; Blendshape::COUNT],
            deltas: Vec::new(),
            normal_deltas: Vec::new(),
        };
        let positions = &mesh.neutral.positions;
        let normals = &mesh.neutral.normals;
        for j in 0..17usize {
            let neighbour_gap: f32 = [j.checked_sub(1), (j < 16).then_some(j + 1)]
                .into_iter()
                .flatten()
                .map(|k| angle_gap(angles[j], angles[k]))
                .fold(f32::INFINITY, f32::min);
            let half_wedge = (0.5 * neighbour_gap).clamp(1.5f32.to_radians(), 6f32.to_radians());
            let anchor = anchors[j];
            let radius = Vec2::new(anchor.x - centre.x, anchor.y - centre.y).length();
            let mut ring: Vec<u32> = (0..positions.len() as u32)
                .filter(|&v| {
                    let (p, n) = (positions[v as usize], normals[v as usize]);
                    let out = Vec2::new(p.x - centre.x, p.y - centre.y);
                    let r = out.length();
                    angle_gap(angle_about(p, centre), angles[j]) <= half_wedge
                        && (0.6 * radius..=1.25 * radius).contains(&r)
                        && (anchor.z - 0.4 * depth..=anchor.z + 0.8 * depth).contains(&p.z)
                        && Vec2::new(n.x, n.y).dot(out) > 0.0
                })
                .collect();
            if ring.len() > MAX_PER_RING {
                let stride = ring.len().div_ceil(MAX_PER_RING);
                ring = ring.into_iter().step_by(stride).collect();
            }
            rings.start[j] = rings.vertex.len() as u32;
            rings.vertex.extend(ring);
        }
        rings.start[17] = rings.vertex.len() as u32;
        rings.base = rings.vertex.iter().map(|&v| positions[v as usize]).collect();
        rings.base_normal = rings.vertex.iter().map(|&v| normals[v as usize]).collect();
        for (shape, dp, dn) in &mesh.deltas {
            let d: Vec<Vec3> = rings.vertex.iter().map(|&v| dp[v as usize]).collect();
            let e: Vec<Vec3> = rings.vertex.iter().map(|&v| dn[v as usize]).collect();
            if d.iter().chain(&e).any(|x| *x != Vec3::ZERO) {
                rings.slot_of[shape.index()] = rings.deltas.len() as u16;
                rings.deltas.push(d);
                rings.normal_deltas.push(e);
            }
        }
        rings
    }

    /// Number of candidates of jaw point `j`.
    pub(crate) fn len_of(&self, j: usize) -> usize {
        (self.start[j + 1] - self.start[j]) as usize
    }

    /// The silhouette jaw points in pixels, and for each the candidate index that weighs most
    /// (`None` when no candidate is on the contour and the anchor is kept).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn silhouette(
        &self,
        weights: &Weights,
        warp: Option<&IdentityWarp>,
        world_from_model: &Affine3A,
        camera: &Camera,
        camera_from_world: &Affine3A,
        anchors_px: &[Vec2; 68],
    ) -> ([Vec2; 17], [Option<u32>; 17]) {
        let mut active = [(0u16, 0f32); Blendshape::COUNT];
        let mut n_active = 0;
        for (shape, w) in weights.nonzero() {
            let slot = self.slot_of[shape.index()];
            if slot != NO_SLOT {
                active[n_active] = (slot, w);
                n_active += 1;
            }
        }
        let camera_from_model = *camera_from_world * *world_from_model;
        let to_px = |q: Vec3A| {
            let inv = -1.0 / q.z;
            Vec2::new(
                camera.principal_px.x + camera.focal_px * q.x * inv,
                camera.principal_px.y - camera.focal_px * q.y * inv,
            )
        };
        let warped = |p: Vec3| warp.map_or(p, |w| w.apply(p));
        let centre = camera_from_model.transform_point3a(Vec3A::from(warped(self.centre)));
        let mut points = *anchors_px.first_chunk::<17>().expect("68 ≥ 17");
        let mut chosen = [None; 17];
        if centre.z >= 0.0 {
            return (points, chosen);
        }
        let c = to_px(centre);
        for j in 0..17 {
            let Some(u) = (anchors_px[j] - c).try_normalize() else { continue };
            let s_anchor = (anchors_px[j] - c).dot(u);
            let (mut sum, mut total, mut best) = (Vec2::ZERO, 0.0f32, (0.0f32, None));
            for i in self.start[j] as usize..self.start[j + 1] as usize {
                let (mut p, mut n) = (self.base[i], self.base_normal[i]);
                for &(slot, w) in &active[..n_active] {
                    p += self.deltas[slot as usize][i] * w;
                    n += self.normal_deltas[slot as usize][i] * w;
                }
                let q = camera_from_model.transform_point3a(Vec3A::from(warped(p)));
                if q.z >= 0.0 {
                    continue;
                }
                // Normals skip the identity warp: its Jacobian tilts them by a few degrees at most,
                // well inside the contour band.
                let n = camera_from_model.transform_vector3a(Vec3A::from(n));
                let cos = n.dot(q) / (n.length() * q.length()).max(1e-12);
                let on_contour = 1.0 - cos.abs() / CONTOUR_COS;
                if on_contour <= 0.0 {
                    continue;
                }
                let px = to_px(q);
                let s = (px - c).dot(u);
                // Distance beyond the innermost allowed position: weights fall off gently
                // outwards (the soft arg-min) and steeply inwards (the margin), continuously.
                let beyond = s - (s_anchor - MARGIN_PX);
                if beyond < -1.0 {
                    // Deeper inside than the margin: an inner fold (lips, nostrils), not the outline.
                    continue;
                }
                let falloff = if beyond >= 0.0 { beyond / SOFTNESS_PX } else { -beyond / INSIDE_SOFTNESS_PX };
                let weight = on_contour * (-falloff.min(80.0)).exp();
                sum += px * weight;
                total += weight;
                if weight > best.0 {
                    best = (weight, Some(i as u32));
                }
            }
            if total > 0.0 && total.is_finite() {
                points[j] = sum / total;
                chosen[j] = best.1;
            }
        }
        (points, chosen)
    }
}
