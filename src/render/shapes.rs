//! Procedural meshes for tests and benchmarks: a plane, a UV sphere and a bumpy (displaced)
//! sphere, as the same `Topology` + `PosedMesh` pair a loaded avatar gives.

use std::f32::consts::PI;

use glam::{Vec2, Vec3, Vec4};

use crate::avatar::{PosedMesh, Topology};

/// A square of side `size` centred at `centre`, facing +Z, split into `cells × cells` quads.
#[must_use]
pub fn plane(centre: Vec3, size: f32, cells: u32) -> (Topology, PosedMesh) {
    let cells = cells.max(1);
    let n = cells + 1;
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (u, v) = (i as f32 / cells as f32, j as f32 / cells as f32);
            positions.push(centre + Vec3::new((u - 0.5) * size, (0.5 - v) * size, 0.0));
            uvs.push(Vec2::new(u, v));
        }
    }
    let mut triangles = Vec::new();
    for j in 0..cells {
        for i in 0..cells {
            let a = j * n + i;
            let (b, c, d) = (a + 1, a + n, a + n + 1);
            triangles.push([a, c, b]);
            triangles.push([b, c, d]);
        }
    }
    let normals = vec![Vec3::Z; positions.len()];
    finish(triangles, uvs, positions, normals)
}

/// A UV sphere of `radius` around `centre` with `rings × segments` quads; each vertex is pushed
/// out along its normal by `bump(direction)` times the radius.
#[must_use]
pub fn sphere_with(
    centre: Vec3,
    radius: f32,
    rings: u32,
    segments: u32,
    bump: impl Fn(Vec3) -> f32,
) -> (Topology, PosedMesh) {
    let (rings, segments) = (rings.max(2), segments.max(3));
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    for r in 0..=rings {
        let theta = PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = 2.0 * PI * s as f32 / segments as f32;
            let dir = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            positions.push(centre + dir * radius * (1.0 + bump(dir)));
            normals.push(dir);
            uvs.push(Vec2::new(s as f32 / segments as f32, r as f32 / rings as f32));
        }
    }
    let row = segments + 1;
    let mut triangles = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let a = r * row + s;
            let (b, c, d) = (a + 1, a + row, a + row + 1);
            if r != 0 {
                triangles.push([a, b, c]);
            }
            if r != rings - 1 {
                triangles.push([b, d, c]);
            }
        }
    }
    // Seam and pole vertices are duplicated: close the mesh by welding them for shading only
    // (positions coincide exactly because the same angles are used).
    finish(triangles, uvs, positions, normals)
}

/// A smooth UV sphere.
#[must_use]
pub fn sphere(centre: Vec3, radius: f32, rings: u32, segments: u32) -> (Topology, PosedMesh) {
    sphere_with(centre, radius, rings, segments, |_| 0.0)
}

/// The benchmark mesh: a sphere of radius 0.1 m with smooth bumps of ±5 %, about `triangles`
/// triangles.
#[must_use]
pub fn bumpy_sphere(triangles: u32) -> (Topology, PosedMesh) {
    let rings = ((triangles as f32 / 4.0).sqrt()).round().max(2.0) as u32;
    sphere_with(Vec3::ZERO, 0.1, rings, 2 * rings, |d| {
        0.05 * (7.0 * d.x).sin() * (5.0 * d.y).cos() * (3.0 * d.z + 1.0).sin()
    })
}

fn finish(
    triangles: Vec<[u32; 3]>,
    uvs: Vec<Vec2>,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
) -> (Topology, PosedMesh) {
    let topology = Topology {
        triangle_materials: vec![0; triangles.len()],
        colors: vec![Vec4::ONE; positions.len()],
        triangles,
        uvs,
    };
    (topology, PosedMesh { positions, normals })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_orientation() {
        let (t, m) = plane(Vec3::ZERO, 2.0, 3);
        assert_eq!(t.triangles.len(), 18);
        assert_eq!(m.positions.len(), 16);
        for tri in &t.triangles {
            let p = tri.map(|i| m.positions[i as usize]);
            assert!((p[1] - p[0]).cross(p[2] - p[0]).z > 0.0, "counter-clockwise seen from +Z");
        }
        let (t, m) = bumpy_sphere(20_000);
        assert!((t.triangles.len() as i32 - 20_000).abs() < 1_000, "{}", t.triangles.len());
        for tri in t.triangles.iter().step_by(97) {
            let p = tri.map(|i| m.positions[i as usize]);
            let outward = (p[1] - p[0]).cross(p[2] - p[0]).dot(p[0] + p[1] + p[2]);
            assert!(outward > 0.0, "sphere triangles face outwards");
        }
    }
}
