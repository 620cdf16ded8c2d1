//! The brows: thin raised lenses laid on the skin grid above each eye, so they move exactly as
//! the skin under them does (each brow vertex is a skin vertex lifted along its normal).

use glam::DVec3;

use super::mesh::Part;
use super::skin::Skin;

const INNER_X: f64 = 0.015;
const OUTER_X: f64 = 0.059;

/// The brows part and, per brow vertex, the skin vertex under it and its height above it.
#[derive(Clone, Debug)]
pub struct Brows {
    /// Geometry (neutral positions are filled in by [`Brows::place`]).
    pub part: Part,
    /// The skin vertex each brow vertex sits on.
    pub skin_vertex: Vec<u32>,
    /// Height above the skin, metres.
    pub lift_m: Vec<f64>,
}

/// Centre line height of the brow at `u` along it (0 inner end, 1 outer end): an arch peaking
/// two fifths of the way out.
#[must_use]
pub fn centre_y(u: f64) -> f64 {
    0.0175 + 0.0065 * (std::f64::consts::PI * (0.1 + 0.8 * u)).sin() - 0.002 * u
}

/// Brow height (top edge to bottom edge) at `u`: thick inner end, thin tail.
#[must_use]
pub fn thickness(u: f64) -> f64 {
    0.0085 * (1.0 - u) + 0.0035 * u
}

/// Position along the brow of a point at `x`, if inside its length.
#[must_use]
pub fn along(x: f64) -> Option<f64> {
    let u = (x.abs() - INNER_X) / (OUTER_X - INNER_X);
    (0.0..=1.0).contains(&u).then_some(u)
}

/// 1 on the brow's centre line, falling to 0 at its edges and ends.
fn coverage(p: DVec3) -> f64 {
    let Some(u) = along(p.x) else { return 0.0 };
    if p.z < 0.02 {
        return 0.0;
    }
    let v = (p.y - centre_y(u)) / (0.5 * thickness(u));
    let across = (1.0 - v * v).max(0.0);
    let ends = super::mouth::smoothstep(0.0, 0.08, u) * super::mouth::smoothstep(1.0, 0.88, u);
    across * ends
}

impl Brows {
    /// Picks the skin grid cells covered by the brows (judged on the closed grid).
    #[must_use]
    pub fn on(skin: &Skin) -> Self {
        let n = skin.azimuths.len();
        let mut brow_of_skin = vec![u32::MAX; skin.closed.len()];
        let mut brows = Brows { part: Part::default(), skin_vertex: Vec::new(), lift_m: Vec::new() };
        let mut id = |s: u32, brows: &mut Brows| {
            if brow_of_skin[s as usize] == u32::MAX {
                brow_of_skin[s as usize] = brows.skin_vertex.len() as u32;
                brows.skin_vertex.push(s);
                let c = coverage(skin.closed[s as usize]);
                brows.lift_m.push(0.00015 + 0.0011 * super::mouth::smoothstep(0.0, 0.5, c));
            }
            brow_of_skin[s as usize]
        };
        for r in 0..skin.eye_row {
            for j in 0..n {
                let j1 = (j + 1) % n;
                let quad = [skin.grid(r, j), skin.grid(r, j1), skin.grid(r + 1, j1), skin.grid(r + 1, j)];
                if quad.iter().all(|&q| coverage(skin.closed[q as usize]) > 0.0) {
                    let [a, b, c, d] = quad.map(|q| id(q, &mut brows));
                    if j < n / 2 {
                        brows.part.triangles.push([a, d, c]);
                        brows.part.triangles.push([a, c, b]);
                    } else {
                        brows.part.triangles.push([a, d, b]);
                        brows.part.triangles.push([b, d, c]);
                    }
                }
            }
        }
        brows.part.mirror =
            brows.skin_vertex.iter().map(|&s| brow_of_skin[skin.part.mirror[s as usize] as usize]).collect();
        brows
    }

    /// Brow positions for skin positions and normals (neutral or displaced).
    #[must_use]
    pub fn place(&self, skin_positions: &[DVec3], skin_normals: &[DVec3]) -> Vec<DVec3> {
        self.skin_vertex
            .iter()
            .zip(&self.lift_m)
            .map(|(&s, &lift)| skin_positions[s as usize] + skin_normals[s as usize] * lift)
            .collect()
    }
}
