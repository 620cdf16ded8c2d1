//! Mirror-symmetric triangle meshes: the vertex mirror map, reflection through x = 0, and smooth
//! per-vertex normals that stay exactly symmetric.

use glam::DVec3;

/// Reflection through the mid-plane x = 0.
#[must_use]
pub fn reflect(v: DVec3) -> DVec3 {
    DVec3::new(-v.x, v.y, v.z)
}

/// One primitive under construction: positions, counter-clockwise triangles and the mirror map
/// (`mirror[v]` is the vertex at `v`'s reflected place; `mirror[mirror[v]] == v`).
#[derive(Clone, Debug, Default)]
pub struct Part {
    /// Neutral positions, metres.
    pub positions: Vec<DVec3>,
    /// Counter-clockwise (seen from outside) vertex triples.
    pub triangles: Vec<[u32; 3]>,
    /// Mirror partner of each vertex.
    pub mirror: Vec<u32>,
}

impl Part {
    /// Smooth normals of this topology with the given positions (see [`smooth_normals`]).
    #[must_use]
    pub fn normals_of(&self, positions: &[DVec3]) -> Vec<DVec3> {
        smooth_normals(positions, &self.triangles)
    }

    /// Smooth normals of a mirror-symmetric pose, made exactly symmetric (see [`symmetrize`]).
    #[must_use]
    pub fn symmetric_normals_of(&self, positions: &[DVec3]) -> Vec<DVec3> {
        symmetrize(&self.normals_of(positions), &self.mirror)
    }
}

/// Area-weighted vertex normals.
#[must_use]
pub fn smooth_normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut sums = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            sums[i as usize] += n;
        }
    }
    sums.iter().map(|s| s.normalize_or(DVec3::Z)).collect()
}

/// Makes a per-vertex vector field exactly mirror-symmetric: `out[mirror[v]] = reflect(out[v])`.
/// Summation order differs between a vertex and its mirror partner, so the partner with the
/// lower index is kept and the other reflected from it; mid-plane vectors lose their x.
#[must_use]
pub fn symmetrize(values: &[DVec3], mirror: &[u32]) -> Vec<DVec3> {
    let mut out = values.to_vec();
    for (v, &m) in mirror.iter().enumerate() {
        let m = m as usize;
        if m == v {
            out[v].x = 0.0;
        } else if m > v {
            out[m] = reflect(out[v]);
        }
    }
    out
}

/// Whether a [`polar_lattice`] closes its front pole with a fan around one vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrontPole {
    /// A vertex at the pole and a fan of triangles to the first ring (a cap).
    Closed,
    /// The first ring is left open (a ring-shaped part, like the iris).
    Open,
}

/// A unit-sphere-like lattice around the +Z axis: `rings` rings from the front pole to the back
/// pole and `segments` vertices per ring, placed by `place(polar_rad, around_rad)`. Returns the
/// part without a mirror map (the caller pairs whole copies).
#[must_use]
pub fn polar_lattice(
    rings: usize,
    segments: usize,
    polar_range_rad: (f64, f64),
    front_pole: FrontPole,
    place: impl Fn(f64, f64) -> DVec3,
) -> Part {
    let mut part = Part::default();
    let (start, end) = polar_range_rad;
    let front = if front_pole == FrontPole::Closed {
        part.positions.push(place(0.0, 0.0));
        Some(0u32)
    } else {
        None
    };
    let first_ring = part.positions.len() as u32;
    for i in 0..rings {
        let polar = start + (end - start) * i as f64 / (rings - 1).max(1) as f64;
        for j in 0..segments {
            let around = std::f64::consts::TAU * j as f64 / segments as f64;
            part.positions.push(place(polar, around));
        }
    }
    let at = |i: usize, j: usize| first_ring + (i * segments + j % segments) as u32;
    if let Some(f) = front {
        for j in 0..segments {
            part.triangles.push([f, at(0, j), at(0, j + 1)]);
        }
    }
    for i in 0..rings - 1 {
        for j in 0..segments {
            let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
            part.triangles.push([a, d, c]);
            part.triangles.push([a, c, b]);
        }
    }
    part
}
