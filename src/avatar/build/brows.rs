//! The brows: a thin raised strip above each eye, every strip vertex pinned to the skin triangle
//! under it (fixed barycentric weights) and lifted along the interpolated skin normal, so the
//! brows move exactly as the skin under them does in every target.

use glam::{DVec2, DVec3};

use super::mesh::Part;
use super::mouth::smoothstep;
use super::skin::Skin;

const INNER_X: f64 = 0.015;
const OUTER_X: f64 = 0.059;
/// Strip resolution: segments along the brow and across it.
const ALONG: usize = 28;
const ACROSS: usize = 6;

/// The brows part and, per vertex, the skin triangle it rides on.
#[derive(Clone, Debug)]
pub struct Brows {
    /// Geometry (neutral positions are filled in by [`Brows::place`]).
    pub part: Part,
    /// The three skin vertices under each brow vertex and their weights.
    pub pins: Vec<([u32; 3], [f64; 3])>,
    /// Height above the skin, metres.
    pub lift_m: Vec<f64>,
}

/// Centre line height of the brow at `u` along it (0 inner end, 1 outer end): an arch peaking
/// two fifths of the way out.
#[must_use]
pub fn centre_y(u: f64) -> f64 {
    0.0175 + 0.0065 * (std::f64::consts::PI * (0.1 + 0.8 * u)).sin() - 0.002 * u
}

/// Brow height (top edge to bottom edge) at `u`: a rounded inner head, a tapering tail.
#[must_use]
pub fn thickness(u: f64) -> f64 {
    let body = 0.0085 * (1.0 - u) + 0.0032 * u;
    body * (0.45 + 0.55 * smoothstep(0.0, 0.1, u)) * (0.25 + 0.75 * smoothstep(1.0, 0.8, u))
}

/// The index of the strip vertex on the upper edge at step `i` along the +X brow.
#[must_use]
pub fn upper_edge(i: usize) -> u32 {
    (i * (ACROSS + 1) + ACROSS) as u32
}

/// The index of the strip vertex on the centre line at step `i` along the +X brow.
#[must_use]
pub fn centre_line(i: usize) -> u32 {
    (i * (ACROSS + 1) + ACROSS / 2) as u32
}

/// Number of steps along a brow (vertices along = this + 1).
pub const STEPS_ALONG: usize = ALONG;

impl Brows {
    /// Lays the strips on the skin's neutral surface.
    #[must_use]
    pub fn on(skin: &Skin) -> Self {
        let positions = &skin.part.positions;
        let front: Vec<&[u32; 3]> = skin
            .part
            .triangles
            .iter()
            .filter(|t| t.iter().all(|&i| positions[i as usize].x > 0.0 && positions[i as usize].z > 0.03))
            .collect();
        let mut pins = Vec::new();
        let mut lift_m = Vec::new();
        for i in 0..=ALONG {
            let u = i as f64 / ALONG as f64;
            for k in 0..=ACROSS {
                let v = 2.0 * k as f64 / ACROSS as f64 - 1.0;
                let target =
                    DVec2::new(INNER_X + (OUTER_X - INNER_X) * u, centre_y(u) + 0.5 * v * thickness(u));
                pins.push(pin(positions, &front, target));
                lift_m.push(0.0002 + 0.0011 * (1.0 - v * v));
            }
        }
        let n = pins.len() as u32;
        let mirrored: Vec<([u32; 3], [f64; 3])> =
            pins.iter().map(|(t, w)| (t.map(|i| skin.part.mirror[i as usize]), *w)).collect();
        pins.extend(mirrored);
        lift_m.extend_from_within(..);
        let mut part = Part::default();
        let at = |i: usize, k: usize| (i * (ACROSS + 1) + k) as u32;
        for i in 0..ALONG {
            for k in 0..ACROSS {
                // Along +u runs towards +X, along +k upwards: (a, b, c) counter-clockwise from the front.
                let (a, b, c, d) = (at(i, k), at(i + 1, k), at(i + 1, k + 1), at(i, k + 1));
                part.triangles.push([a, b, c]);
                part.triangles.push([a, c, d]);
            }
        }
        let left = part.triangles.clone();
        part.triangles.extend(left.iter().map(|&[a, b, c]| [a + n, c + n, b + n]));
        part.mirror = (n..2 * n).chain(0..n).collect();
        Brows { part, pins, lift_m }
    }

    /// Brow positions for skin positions and normals (neutral or displaced).
    #[must_use]
    pub fn place(&self, skin_positions: &[DVec3], skin_normals: &[DVec3]) -> Vec<DVec3> {
        let half = self.pins.len() / 2;
        let mut out: Vec<DVec3> = self.pins[..half]
            .iter()
            .zip(&self.lift_m)
            .map(|((t, w), &lift)| on_skin(skin_positions, skin_normals, t, w, lift))
            .collect();
        // The −X strip is computed the same way; on a symmetric pose it is the exact reflection.
        let right: Vec<DVec3> = self.pins[half..]
            .iter()
            .zip(&self.lift_m[half..])
            .map(|((t, w), &lift)| on_skin(skin_positions, skin_normals, t, w, lift))
            .collect();
        out.extend(right);
        out
    }
}

fn on_skin(positions: &[DVec3], normals: &[DVec3], t: &[u32; 3], w: &[f64; 3], lift: f64) -> DVec3 {
    let p: DVec3 = (0..3).map(|k| positions[t[k] as usize] * w[k]).sum();
    let n: DVec3 = (0..3).map(|k| normals[t[k] as usize] * w[k]).sum();
    p + n.normalize_or(DVec3::Z) * lift
}

/// The front-facing skin triangle whose frontal projection holds `target`, frontmost first,
/// with the barycentric weights of `target` in it.
fn pin(positions: &[DVec3], front: &[&[u32; 3]], target: DVec2) -> ([u32; 3], [f64; 3]) {
    let mut best: Option<([u32; 3], [f64; 3], f64)> = None;
    for &&t in front {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let d = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
        if d <= 1e-14 {
            continue;
        }
        let wa = ((b.x - target.x) * (c.y - target.y) - (c.x - target.x) * (b.y - target.y)) / d;
        let wb = ((c.x - target.x) * (a.y - target.y) - (a.x - target.x) * (c.y - target.y)) / d;
        let wc = 1.0 - wa - wb;
        if wa < -1e-9 || wb < -1e-9 || wc < -1e-9 {
            continue;
        }
        let z = wa * a.z + wb * b.z + wc * c.z;
        if best.is_none_or(|(_, _, bz)| z > bz) {
            best = Some((t, [wa, wb, wc], z));
        }
    }
    let (t, w, _) = best.expect("the brow lies over the front of the skin");
    (t, w)
}
