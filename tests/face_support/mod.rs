//! A synthetic test head for the generator's tests and benchmark: an ellipsoid mesh with 68
//! anchors laid out like the iBUG scheme on its front and a few smooth blendshape fields, so the
//! pipeline (basis, warp, pose, camera, contour, noise) can be checked without the bundled avatar.
#![allow(dead_code)]

pub mod glb;

use glam::{Vec2, Vec3};
use yanimoji::avatar::PosedMesh;
use yanimoji::face::{FaceModel, Generator, MeshBasis};
use yanimoji::Blendshape;

/// Semi-axes of the head ellipsoid in metres (x half-width, y half-height, z half-depth).
pub const AXES: Vec3 = Vec3::new(0.075, 0.115, 0.095);
/// The head centre in model space.
pub const CENTRE: Vec3 = Vec3::new(0.0, 1.6, 0.0);

/// The front of the ellipsoid at (x, y) (model space, relative to the centre).
pub fn surface(x: f32, y: f32) -> Vec3 {
    let s = 1.0 - (x / AXES.x).powi(2) - (y / AXES.y).powi(2);
    CENTRE + Vec3::new(x, y, AXES.z * s.max(0.0).sqrt())
}

/// 68 points (x, y) in metres relative to the head centre, x towards the subject's left. Index
/// layout from `docs/faces.md` §1: 36–41 and 17–21 are the subject's right (−x).
pub fn template() -> [Vec2; 68] {
    let mut p = [Vec2::ZERO; 68];
    for (k, q) in p.iter_mut().take(17).enumerate() {
        let phi = std::f32::consts::PI * k as f32 / 16.0;
        // On the frontal outline ring, slightly inside so the anchor is on the surface.
        *q = Vec2::new(-0.072 * phi.cos(), 0.005 - 0.1 * phi.sin());
    }
    for k in 0..5 {
        let t = k as f32 / 4.0;
        p[17 + k] = Vec2::new(-0.052 + 0.04 * t, 0.045 + 0.006 * (std::f32::consts::PI * t).sin());
        p[26 - k] = Vec2::new(-p[17 + k].x, p[17 + k].y);
    }
    for k in 0..4 {
        p[27 + k] = Vec2::new(0.0, 0.03 - 0.014 * k as f32);
    }
    for k in 0..5 {
        p[31 + k] = Vec2::new(-0.012 + 0.006 * k as f32, -0.022 + if k == 2 { -0.003 } else { 0.0 });
    }
    // Both eyes run image-left to image-right along the upper lid, back along the lower.
    let eye = |c: f32| -> [Vec2; 6] {
        let (w, h) = (0.015, 0.005);
        [
            Vec2::new(c - w, 0.03),
            Vec2::new(c - w / 3.0, 0.03 + h),
            Vec2::new(c + w / 3.0, 0.03 + h),
            Vec2::new(c + w, 0.03),
            Vec2::new(c + w / 3.0, 0.03 - h),
            Vec2::new(c - w / 3.0, 0.03 - h),
        ]
    };
    p[36..42].copy_from_slice(&eye(-0.032));
    p[42..48].copy_from_slice(&eye(0.032));
    for k in 0..7 {
        let t = k as f32 / 6.0;
        let x = -0.027 + 0.054 * t;
        p[48 + k] = Vec2::new(x, -0.045 + 0.008 * (std::f32::consts::PI * t).sin());
    }
    for k in 0..5 {
        let t = (k + 1) as f32 / 6.0;
        p[55 + k] = Vec2::new(0.027 - 0.054 * t, -0.045 - 0.01 * (std::f32::consts::PI * t).sin());
    }
    p[60] = Vec2::new(-0.022, -0.045);
    p[64] = Vec2::new(0.022, -0.045);
    for k in 0..3 {
        p[61 + k] = Vec2::new(-0.011 + 0.011 * k as f32, -0.043);
        p[67 - k] = Vec2::new(-0.011 + 0.011 * k as f32, -0.047);
    }
    p
}

/// A few smooth blendshape fields (displacements in metres at model-space point `q`).
pub fn field(shape: Blendshape, q: Vec3) -> Vec3 {
    let rel = q - CENTRE;
    let bump = |c: Vec2, r: f32| (-(Vec2::new(rel.x, rel.y) - c).length_squared() / (2.0 * r * r)).exp();
    match shape {
        // The lower face drops by up to 12 mm below the mouth line.
        Blendshape::JawOpen => {
            let low = 1.0 / (1.0 + ((rel.y + 0.046) / 0.002).exp());
            Vec3::new(0.0, -0.012 * low, 0.0)
        }
        // The subject's left upper lid (43, 44 at +x) comes down 10 mm.
        Blendshape::EyeBlinkL => Vec3::new(
            0.0,
            -0.01 * bump(Vec2::new(0.032, 0.035), 0.004) * f32::from(u8::from(rel.y > 0.031)),
            0.0,
        ),
        // The subject's right mouth corner (48, at −x) goes up and out.
        Blendshape::MouthSmileR => Vec3::new(-0.004, 0.006, 0.0) * bump(Vec2::new(-0.027, -0.045), 0.01),
        _ => Vec3::ZERO,
    }
}

/// Shapes with a field.
pub const SHAPES: [Blendshape; 3] = [Blendshape::JawOpen, Blendshape::EyeBlinkL, Blendshape::MouthSmileR];

/// The ellipsoid mesh, `rings` latitude rows × `segments` longitudes (poles excluded).
pub fn mesh(rings: usize, segments: usize) -> PosedMesh {
    let mut mesh = PosedMesh::default();
    for i in 1..rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segments {
            let phi = std::f32::consts::TAU * j as f32 / segments as f32;
            let unit = Vec3::new(theta.sin() * phi.sin(), theta.cos(), theta.sin() * phi.cos());
            let p = unit * AXES;
            mesh.positions.push(CENTRE + p);
            mesh.normals.push((p / (AXES * AXES)).normalize());
        }
    }
    mesh
}

/// The triangles of [`mesh`]`(rings, segments)`, counter-clockwise seen from outside; triangle
/// `2 · ((i − 1) · segments + j)` starts at row `i`, longitude `j` (the poles are left open).
pub fn triangles(rings: usize, segments: usize) -> Vec<[u32; 3]> {
    let vertex = |i: usize, j: usize| ((i - 1) * segments + j % segments) as u32;
    let mut t = Vec::new();
    for i in 1..rings - 1 {
        for j in 0..segments {
            let (a, b, c, d) = (vertex(i, j), vertex(i + 1, j), vertex(i, j + 1), vertex(i + 1, j + 1));
            t.push([a, b, c]);
            t.push([b, d, c]);
        }
    }
    t
}

/// The synthetic face model with a mesh of about `rings × segments` vertices.
pub fn model(rings: usize, segments: usize) -> FaceModel {
    let anchors = template().map(|p| surface(p.x, p.y));
    let mut deltas = Box::new([[Vec3::ZERO; 68]; Blendshape::COUNT]);
    for shape in SHAPES {
        deltas[shape.index()] = anchors.map(|a| field(shape, a));
    }
    let neutral = mesh(rings, segments);
    let mesh_deltas = SHAPES
        .iter()
        .map(|&s| {
            let dp: Vec<Vec3> = neutral.positions.iter().map(|&p| field(s, p)).collect();
            (s, dp, vec![Vec3::ZERO; neutral.positions.len()])
        })
        .collect();
    let basis = MeshBasis { neutral, triangles: triangles(rings, segments), deltas: mesh_deltas };
    FaceModel::from_parts(anchors, deltas, Some(CENTRE - Vec3::new(0.0, 0.08, 0.02)), &basis).unwrap()
}

/// A generator on the synthetic head with its default camera.
pub fn generator() -> Generator {
    Generator::new(model(96, 192))
}
