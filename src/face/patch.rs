//! The face patch the silhouette contour searches: the mesh triangles of the lower face between
//! the ears, chosen once on the neutral mesh, with their edge adjacency and a linear morph basis.
//!
//! Region (model space, neutral mesh; angles and radii about the face centre in the frontal xy
//! plane, z the depth): from [`REACH_BEYOND_ENDS_DEG`] above jaw point 0 round the chin to as far
//! above jaw point 16, radius between [`INNER_RADIUS`] and [`OUTER_RADIUS`] times the jaw line's
//! radius at that angle (interpolated between the 17 anchors), and no deeper than [`BACK_DEPTH`]
//! face depths behind the jaw line. The outer radius leaves out the neck below the jaw line, the
//! depth limit the ears behind its ends; the inner radius the nose and the middle of the face.

use glam::{Vec2, Vec3};

use crate::avatar::PosedMesh;
use crate::blendshape::Blendshape;

/// A mesh, its triangles and its 51 blendshape displacements (positions and normals), the raw
/// input of [`super::FaceModel::from_parts`].
#[derive(Clone, Debug, Default)]
pub struct MeshBasis {
    /// The neutral mesh.
    pub neutral: PosedMesh,
    /// Triangles (vertex indices, counter-clockwise seen from outside); without them the
    /// silhouette contour keeps the anchors.
    pub triangles: Vec<[u32; 3]>,
    /// `(shape, position deltas, normal deltas)`; shapes that move no vertex may be left out.
    pub deltas: Vec<(Blendshape, Vec<Vec3>, Vec<Vec3>)>,
}

/// The patch extends this far (degrees about the face centre) beyond jaw points 0 and 16. With the
/// head turned 30° and tipped 15°, jaw point 0's ray meets the far cheek's outline beside the eye,
/// beyond 20° and inside 0.6 jaw radii; there, tipped 10–15° either way, points 2, 3, 13 and 14
/// meet it inside 0.6 jaw radii along the jaw too.
pub const REACH_BEYOND_ENDS_DEG: f32 = 30.0;

/// Inner limit of the patch, a fraction of the jaw line's radius (see [`REACH_BEYOND_ENDS_DEG`]).
pub const INNER_RADIUS: f32 = 0.4;

/// Outer limit of the patch, a fraction of the jaw line's radius: the jaw line's own outline at
/// any pose lies inside (it is on or in front of the anchors), the neck below it does not.
pub const OUTER_RADIUS: f32 = 1.08;

/// Depth limit of the patch behind the jaw line, in face depths (nose tip to jaw ends, 8.9 cm on
/// the bundled avatar): 2 cm there, in front of the ears, which start 2–3.5 cm behind points 0/16.
pub const BACK_DEPTH: f32 = 0.25;

/// Depth tolerance of the outline search, a fraction of the face depth: 4.5 mm on the bundled
/// avatar, above the depth steps of its surface between neighbouring rays at grazing angles
/// (≤ 3 mm) and below the smallest occlusion (the jaw over the neck with the mouth open, 9.6 mm).
pub const FOLD_TOLERANCE: f32 = 0.05;

/// No neighbour across this edge: the patch's (or the mesh's) border.
pub(crate) const BORDER: u32 = u32::MAX;

const NO_SLOT: u16 = u16::MAX;

/// The patch: its vertices, triangles, adjacency and morph basis.
#[derive(Clone, Debug)]
pub(crate) struct FacePatch {
    /// The face centre the search lines start from (model space).
    pub(crate) centre: Vec3,
    /// Mesh vertex index of each patch vertex.
    pub(crate) vertex: Vec<u32>,
    /// Neutral positions of the patch vertices.
    pub(crate) base: Vec<Vec3>,
    /// Triangles as patch vertex indices, counter-clockwise seen from outside.
    pub(crate) triangles: Vec<[u32; 3]>,
    /// For triangle `t`, the triangle across edge `k` (`t[k]` → `t[(k + 1) % 3]`), or [`BORDER`].
    pub(crate) neighbours: Vec<[u32; 3]>,
    /// For triangle `t`, bit `k` set when edge `k` is on the patch's back border: a border edge
    /// with, across it in the mesh, skin left out for lying too deep (the side of the face running
    /// on towards the ear), where the face as annotators see it ends on the near side of a turned
    /// head.
    pub(crate) back_border: Vec<u8>,
    /// Depth within which the surface beyond a contour crossing is the same surface running on
    /// (metres): [`FOLD_TOLERANCE`] of the face depth.
    pub(crate) tolerance_m: f32,
    /// Triangles in each jaw point's sector (the angles nearer its anchor than its neighbours').
    pub(crate) per_sector: [u32; 17],
    slot_of: [u16; Blendshape::COUNT],
    deltas: Vec<SparseDelta>,
}

/// One blendshape's displacement of the patch, only where it moves a vertex: most shapes move a
/// few hundred of its thousands of vertices, and adding a zero leaves a position as it was.
#[derive(Clone, Debug)]
struct SparseDelta {
    vertices: Vec<u32>,
    offsets: Vec<Vec3>,
}

/// `atan2` of `p − c` in the xy plane.
fn angle_about(p: Vec3, c: Vec3) -> f32 {
    (p.y - c.y).atan2(p.x - c.x)
}

/// `a − b` wrapped into (−π, π].
fn wrapped(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    if d > std::f32::consts::PI {
        d - std::f32::consts::TAU
    } else {
        d
    }
}

/// Piecewise-linear interpolation of `(x, y)` knots sorted by x, constant beyond the ends.
fn interpolate(knots: &[(f32, f32)], x: f32) -> f32 {
    let (first, last) = (knots[0], knots[knots.len() - 1]);
    if x <= first.0 {
        return first.1;
    }
    if x >= last.0 {
        return last.1;
    }
    let k = knots.partition_point(|q| q.0 <= x);
    let (a, b) = (knots[k - 1], knots[k]);
    let t = if b.0 > a.0 { (x - a.0) / (b.0 - a.0) } else { 0.0 };
    a.1 + t * (b.1 - a.1)
}

impl FacePatch {
    /// The face centre: on the mid-plane at the nose tip's height, at the depth of the jaw ends.
    pub(crate) fn centre_of(anchors: &[Vec3; 68]) -> Vec3 {
        let mid_x = 0.5 * (anchors[0].x + anchors[16].x);
        Vec3::new(mid_x, anchors[30].y, 0.5 * (anchors[0].z + anchors[16].z))
    }

    /// The nose tip's depth in front of the centre (metres, at least 1 mm).
    pub(crate) fn face_depth(anchors: &[Vec3; 68]) -> f32 {
        (anchors[30].z - Self::centre_of(anchors).z).abs().max(1e-3)
    }

    /// Chooses the patch on the neutral mesh. A mesh without triangles gives an empty patch (the
    /// silhouette contour then keeps the anchors).
    pub(crate) fn select(anchors: &[Vec3; 68], mesh: &MeshBasis) -> Self {
        let centre = Self::centre_of(anchors);
        let depth = Self::face_depth(anchors);
        let radius = |p: Vec3| Vec2::new(p.x - centre.x, p.y - centre.y).length();
        // Angles measured from the chin's, so the jaw runs from about −110° to +110° unwrapped.
        let chin = angle_about(anchors[8], centre);
        let phi = |p: Vec3| wrapped(angle_about(p, centre), chin);
        let mut radius_knots: Vec<(f32, f32)> =
            (0..17).map(|j| (phi(anchors[j]), radius(anchors[j]))).collect();
        let mut depth_knots: Vec<(f32, f32)> = (0..17).map(|j| (phi(anchors[j]), anchors[j].z)).collect();
        radius_knots.sort_by(|a, b| a.0.total_cmp(&b.0));
        depth_knots.sort_by(|a, b| a.0.total_cmp(&b.0));
        let reach = REACH_BEYOND_ENDS_DEG.to_radians();
        let (lo, hi) = (radius_knots[0].0 - reach, radius_knots[16].0 + reach);
        let positions = &mesh.neutral.positions;
        let inside = |p: Vec3| {
            let a = phi(p);
            let r_jaw = interpolate(&radius_knots, a);
            (lo..=hi).contains(&a)
                && (INNER_RADIUS * r_jaw..=OUTER_RADIUS * r_jaw).contains(&radius(p))
                && p.z >= interpolate(&depth_knots, a) - BACK_DEPTH * depth
        };
        let in_region: Vec<bool> = positions.iter().map(|&p| inside(p)).collect();
        let mut local = vec![u32::MAX; positions.len()];
        let mut patch = FacePatch {
            centre,
            vertex: Vec::new(),
            base: Vec::new(),
            triangles: Vec::new(),
            neighbours: Vec::new(),
            back_border: Vec::new(),
            tolerance_m: FOLD_TOLERANCE * depth,
            per_sector: [0; 17],
            slot_of: [NO_SLOT; Blendshape::COUNT],
            deltas: Vec::new(),
        };
        for t in &mesh.triangles {
            if t.iter().any(|&v| !in_region.get(v as usize).copied().unwrap_or(false)) {
                continue;
            }
            let tri = t.map(|v| {
                if local[v as usize] == u32::MAX {
                    local[v as usize] = patch.vertex.len() as u32;
                    patch.vertex.push(v);
                }
                local[v as usize]
            });
            patch.triangles.push(tri);
        }
        patch.base = patch.vertex.iter().map(|&v| positions[v as usize]).collect();
        patch.neighbours = adjacency(&patch.base, &patch.triangles);
        // Within the fold tolerance of the depth limit: where the limit meets the outer radius,
        // skin left out for its radius still lies at the back of the face.
        let too_deep =
            |p: Vec3| p.z < interpolate(&depth_knots, phi(p)) - (BACK_DEPTH - FOLD_TOLERANCE) * depth;
        patch.back_border = back_borders(positions, &mesh.triangles, &patch, too_deep);
        // Sector j: the angles between the midpoints to the neighbouring anchors' angles.
        let angles: Vec<f32> = (0..17).map(|j| phi(anchors[j])).collect();
        for t in &patch.triangles {
            let a = phi(t.iter().map(|&v| patch.base[v as usize]).sum::<Vec3>() / 3.0);
            if let Some(j) = (0..17).min_by(|&i, &k| (a - angles[i]).abs().total_cmp(&(a - angles[k]).abs()))
            {
                patch.per_sector[j] += 1;
            }
        }
        for (shape, dp, _) in &mesh.deltas {
            let (vertices, offsets): (Vec<u32>, Vec<Vec3>) = (0..patch.vertex.len() as u32)
                .map(|i| (i, dp[patch.vertex[i as usize] as usize]))
                .filter(|(_, d)| *d != Vec3::ZERO)
                .unzip();
            if !vertices.is_empty() {
                patch.slot_of[shape.index()] = patch.deltas.len() as u16;
                patch.deltas.push(SparseDelta { vertices, offsets });
            }
        }
        patch
    }

    /// The morphed patch positions for `weights` (model space) into `out`.
    pub(crate) fn morph_into(&self, weights: &crate::blendshape::Weights, out: &mut Vec<Vec3>) {
        out.clear();
        out.extend_from_slice(&self.base);
        for (shape, w) in weights.nonzero() {
            let slot = self.slot_of[shape.index()];
            if slot != NO_SLOT {
                let delta = &self.deltas[slot as usize];
                for (&v, d) in delta.vertices.iter().zip(&delta.offsets) {
                    out[v as usize] += *d * w;
                }
            }
        }
    }
}

/// Each patch triangle's back-border edges as a bit mask (see [`FacePatch::back_border`]): border
/// edges that some mesh triangle shares (vertices welded by position) with a vertex `too_deep`.
fn back_borders(
    positions: &[Vec3],
    mesh_triangles: &[[u32; 3]],
    patch: &FacePatch,
    too_deep: impl Fn(Vec3) -> bool,
) -> Vec<u8> {
    let key = |p: Vec3| p.to_array().map(f32::to_bits);
    let edge = |a: Vec3, b: Vec3| {
        let (ka, kb) = (key(a), key(b));
        if ka <= kb {
            (ka, kb)
        } else {
            (kb, ka)
        }
    };
    let mut deep_edges = std::collections::HashSet::new();
    for t in mesh_triangles {
        let [Some(a), Some(b), Some(c)] = t.map(|v| positions.get(v as usize).copied()) else {
            continue;
        };
        let p = [a, b, c];
        for k in 0..3 {
            if too_deep(p[(k + 2) % 3]) {
                deep_edges.insert(edge(p[k], p[(k + 1) % 3]));
            }
        }
    }
    patch
        .triangles
        .iter()
        .zip(&patch.neighbours)
        .map(|(t, across)| {
            (0..3).fold(0u8, |mask, k| {
                let (a, b) = (patch.base[t[k] as usize], patch.base[t[(k + 1) % 3] as usize]);
                if across[k] == BORDER && deep_edges.contains(&edge(a, b)) {
                    mask | 1 << k
                } else {
                    mask
                }
            })
        })
        .collect()
}

/// Edge adjacency of `triangles`, welding vertices at identical positions (a mesh split along
/// seams is still one surface). An edge with other than two triangles is a border.
fn adjacency(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let key = |v: u32| positions[v as usize].to_array().map(f32::to_bits);
    let mut order: Vec<u32> = (0..positions.len() as u32).collect();
    order.sort_by_key(|&v| (key(v), v));
    let mut canonical = vec![0u32; positions.len()];
    for (i, &v) in order.iter().enumerate() {
        canonical[v as usize] =
            if i > 0 && key(order[i - 1]) == key(v) { canonical[order[i - 1] as usize] } else { v };
    }
    let mut edges: Vec<((u32, u32), u32, u8)> = Vec::with_capacity(3 * triangles.len());
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (canonical[tri[k] as usize], canonical[tri[(k + 1) % 3] as usize]);
            edges.push(((a.min(b), a.max(b)), t as u32, k as u8));
        }
    }
    edges.sort_unstable();
    let mut neighbours = vec![[BORDER; 3]; triangles.len()];
    let mut i = 0;
    while i < edges.len() {
        let mut end = i + 1;
        while end < edges.len() && edges[end].0 == edges[i].0 {
            end += 1;
        }
        if end - i == 2 {
            let ((_, t, k), (_, u, m)) = (edges[i], edges[i + 1]);
            neighbours[t as usize][k as usize] = u;
            neighbours[u as usize][m as usize] = t;
        }
        i = end;
    }
    neighbours
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adjacency_welds_split_vertices_and_marks_borders() {
        // Two triangles sharing the edge (1,0)-(0,1), the second with its own copies of it.
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0), Vec3::X, Vec3::Y];
        let n = adjacency(&p, &[[0, 1, 2], [4, 3, 5]]);
        assert_eq!(n[0], [BORDER, 1, BORDER]);
        assert_eq!(n[1], [BORDER, BORDER, 0]);
    }

    #[test]
    fn back_borders_are_the_border_edges_next_to_skin_left_out_for_depth() {
        // A strip of four triangles along x; the mesh goes on past both ends, to a vertex too
        // deep beyond x = 2 and to one merely outside (not deep) before x = 0.
        let p = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(3.0, 0.5, -1.0),
            Vec3::new(-1.0, 0.5, 0.0),
        ];
        let strip = [[0, 2, 1], [1, 2, 3], [2, 4, 3], [3, 4, 5]];
        let mut mesh = strip.to_vec();
        mesh.extend([[4, 6, 5], [0, 1, 7]]);
        let patch = FacePatch {
            centre: Vec3::ZERO,
            vertex: (0..6).collect(),
            base: p[..6].to_vec(),
            triangles: strip.to_vec(),
            neighbours: adjacency(&p[..6], &strip),
            back_border: Vec::new(),
            tolerance_m: 0.0,
            per_sector: [0; 17],
            slot_of: [NO_SLOT; Blendshape::COUNT],
            deltas: Vec::new(),
        };
        let masks = back_borders(&p, &mesh, &patch, |q| q.z < -0.5);
        // Only the last triangle's edge 4 → 5 (its edge 1) faces the deep vertex.
        assert_eq!(masks, vec![0, 0, 0, 0b010]);
    }

    #[test]
    fn interpolation_is_linear_inside_and_constant_outside() {
        let k = [(0.0, 1.0), (1.0, 3.0), (2.0, 3.0)];
        assert_eq!(interpolate(&k, -1.0), 1.0);
        assert_eq!(interpolate(&k, 0.5), 2.0);
        assert_eq!(interpolate(&k, 5.0), 3.0);
    }
}
