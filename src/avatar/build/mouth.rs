//! The mouth: the dark cavity behind the lips, the jaw's share of each skin vertex, the lip
//! borders (where lip colour and the outer-lip landmarks are), and the jaw hinge.

use glam::{DQuat, DVec3};

use super::mesh::{reflect, Part};
use super::sculpt::{MOUTH_HALF_WIDTH_M, MOUTH_Y};
use super::skin::{Margin, Skin};

/// The jaw hinge (temporomandibular joint), below and in front of the ear; the axis is +X.
pub const JAW_HINGE: DVec3 = DVec3::new(0.0, -0.028, -0.008);
/// Jaw rotation at JawOpen = 1 (≈ 21°, ≈ 33 mm at the lower lip).
pub const JAW_OPEN_RAD: f64 = 0.36;

const CAVITY_CENTRE: DVec3 = DVec3::new(0.0, MOUTH_Y - 0.002, 0.058);
const CAVITY_RADII: DVec3 = DVec3::new(0.026, 0.016, 0.028);

/// Height of the upper lip's vermilion border above the mouth line at `x` (Cupid's bow dips
/// at the midline).
#[must_use]
pub fn upper_lip_height(x: f64) -> f64 {
    let across = (1.0 - (x / MOUTH_HALF_WIDTH_M).powi(2)).max(0.0).sqrt();
    (0.0082 - 0.0016 * (-(x / 0.0035).powi(2)).exp()) * across
}

/// Depth of the lower lip's vermilion border below the mouth line at `x`.
#[must_use]
pub fn lower_lip_depth(x: f64) -> f64 {
    0.0095 * (1.0 - (x / MOUTH_HALF_WIDTH_M).powi(2)).max(0.0).sqrt()
}

/// Smooth step from 0 at `edge0` to 1 at `edge1` (either order).
#[must_use]
pub fn smoothstep(edge0: f64, edge1: f64, x: f64) -> f64 {
    let t = ((x - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// 1 on the upper lip's side of the mouth slit, 0 on the lower's, blended beyond the corners.
#[must_use]
pub fn upper_side(skin: &Skin, v: usize) -> f64 {
    match skin.margin[v] {
        Margin::UpperLip => 1.0,
        Margin::LowerLip => 0.0,
        _ => smoothstep(-0.0015, 0.0015, skin.closed[v].y - MOUTH_Y),
    }
}

/// How much of the jaw's motion skin vertex `v` takes: all of it on the chin and lower lip,
/// half at the mouth corners, none above the upper lip, on the neck or behind the hinge.
#[must_use]
pub fn jaw_weight(skin: &Skin, v: usize) -> f64 {
    let c = skin.closed[v];
    let lateral = (c.x.abs() / MOUTH_HALF_WIDTH_M).min(1.0);
    let centre = 1.0 - lateral * lateral;
    let dy = match skin.margin[v] {
        Margin::UpperLip => 1e-12,
        Margin::LowerLip => -1e-12,
        _ => c.y - MOUTH_Y,
    };
    let w = if dy > 0.0 {
        (0.5 - 0.5 * centre) * super::skin::falloff(dy, 0.018)
    } else {
        1.0 - (0.5 - 0.5 * centre) * super::skin::falloff(dy, 0.025)
    };
    // Under the jaw the skin stretches to the neck instead of turning with the bone (turning it
    // would fold it back into the throat): fade from the chin boss (z ≈ 55 mm) to the neck.
    let under = smoothstep(-0.095, -0.11, c.y);
    let stretch = 1.0 - under + under * smoothstep(0.03, 0.055, c.z);
    w * stretch * smoothstep(-0.15, -0.118, c.y) * smoothstep(-0.035, 0.005, c.z)
}

/// A point turned by `weight` × the full jaw opening about the hinge, and carried forward a
/// little as the condyle glides.
#[must_use]
pub fn open_jaw(p: DVec3, weight: f64) -> DVec3 {
    let turn = DQuat::from_rotation_x(JAW_OPEN_RAD * weight);
    JAW_HINGE + turn * (p - JAW_HINGE) + DVec3::new(0.0, 0.0, 0.004 * weight)
}

/// The jaw's share of a cavity vertex: its floor moves with the jaw, its roof stays.
#[must_use]
pub fn cavity_jaw_weight(p: DVec3) -> f64 {
    smoothstep(MOUTH_Y + 0.003, MOUTH_Y - 0.006, p.y)
}

/// The mouth cavity: a closed ellipsoid facing inwards, mirror-symmetric vertex for vertex.
#[must_use]
pub fn cavity() -> Part {
    let (rings, segments) = (12usize, 24usize);
    let mut part = Part::default();
    let place = |polar: f64, around: f64| {
        let (s, c) = polar.sin_cos();
        let (sa, ca) = around.sin_cos();
        CAVITY_CENTRE + DVec3::new(s * sa, c, s * ca) * CAVITY_RADII
    };
    part.positions.push(place(0.0, 0.0));
    for i in 1..rings {
        let polar = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let around = std::f64::consts::TAU * j as f64 / segments as f64;
            part.positions.push(place(polar, around));
        }
    }
    part.positions.push(place(std::f64::consts::PI, 0.0));
    let at = |i: usize, j: usize| (1 + (i - 1) * segments + j % segments) as u32;
    let bottom = (1 + (rings - 1) * segments) as u32;
    part.mirror = vec![0; part.positions.len()];
    part.mirror[0] = 0;
    part.mirror[bottom as usize] = bottom;
    for i in 1..rings {
        for j in 0..segments {
            part.mirror[at(i, j) as usize] = at(i, segments - j);
            if j > segments / 2 {
                let m = at(i, segments - j) as usize;
                part.positions[at(i, j) as usize] = reflect(part.positions[m]);
            }
        }
        part.positions[at(i, 0) as usize].x = 0.0;
        part.positions[at(i, segments / 2) as usize].x = 0.0;
    }
    // Wound clockwise seen from outside: the cavity is seen from within.
    for j in 0..segments {
        part.triangles.push([0, at(1, j + 1), at(1, j)]);
        part.triangles.push([bottom, at(rings - 1, j), at(rings - 1, j + 1)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
            if j < segments / 2 {
                part.triangles.push([a, c, d]);
                part.triangles.push([a, b, c]);
            } else {
                part.triangles.push([a, b, d]);
                part.triangles.push([b, c, d]);
            }
        }
    }
    part
}
