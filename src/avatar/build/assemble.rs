//! Assembles the finished parts: every morph target as position and normal deltas (normals
//! recomputed on the displaced mesh), `_R` reflected from `_L`, tiny deltas dropped so the
//! targets store sparsely, and the skin's vertex colours.

use glam::{DVec3, Vec3};

use crate::blendshape::Blendshape;

use super::mesh::{reflect, symmetrize};
use super::model::{parts, BuiltPart, Model, SparseDelta};
use super::sculpt::MOUTH_HALF_WIDTH_M;
use super::{mouth, skin, targets};

/// Position deltas below this length (metres) are stored as zero.
const POSITION_EPSILON_M: f64 = 1e-6;
/// Normal deltas below this length are stored as zero.
const NORMAL_EPSILON: f64 = 1e-5;

/// Every part with its 51 targets.
#[must_use]
pub fn finish(model: &Model) -> Vec<BuiltPart> {
    let parts = parts(model);
    let neutral_normals: Vec<Vec<DVec3>> =
        parts.iter().map(|(_, p)| p.symmetric_normals_of(&p.positions)).collect();
    // deltas[shape][part]: dense, f64.
    let mut deltas: Vec<Option<Vec<DenseDelta>>> = vec![None; Blendshape::COUNT];
    for shape in Blendshape::ALL.into_iter().filter(|&s| targets::is_authored(s)) {
        let moved = targets::displaced(model, shape);
        let per_part = parts
            .iter()
            .zip(&moved)
            .zip(&neutral_normals)
            .map(|(((_, part), positions), normals)| {
                let dp: Vec<DVec3> = positions.iter().zip(&part.positions).map(|(a, b)| *a - *b).collect();
                let moved_normals = part.normals_of(positions);
                let dn: Vec<DVec3> = moved_normals.iter().zip(normals).map(|(a, b)| *a - *b).collect();
                if shape.mirror() == shape {
                    (symmetrize(&dp, &part.mirror), symmetrize(&dn, &part.mirror))
                } else {
                    (dp, dn)
                }
            })
            .collect();
        deltas[shape.index()] = Some(per_part);
    }
    for shape in Blendshape::ALL.into_iter().filter(|&s| !targets::is_authored(s)) {
        let source = deltas[shape.mirror().index()].clone().unwrap_or_default();
        let reflected = source
            .iter()
            .zip(&parts)
            .map(|((dp, dn), (_, part))| {
                let flip = |d: &[DVec3]| part.mirror.iter().map(|&m| reflect(d[m as usize])).collect();
                (flip(dp), flip(dn))
            })
            .collect();
        deltas[shape.index()] = Some(reflected);
    }
    parts
        .iter()
        .enumerate()
        .map(|(k, (name, part))| BuiltPart {
            name,
            positions: part.positions.iter().map(|p| p.as_vec3()).collect(),
            normals: neutral_normals[k].iter().map(|n| n.as_vec3().normalize()).collect(),
            colors: (k == 0).then(|| skin_colors(model)),
            triangles: part.triangles.clone(),
            mirror: part.mirror.clone(),
            targets: deltas.iter().map(|d| sparse(&d.as_ref().expect("all shapes built")[k])).collect(),
        })
        .collect()
}

/// Position and normal deltas of every vertex of a part.
type DenseDelta = (Vec<DVec3>, Vec<DVec3>);

fn sparse((dp, dn): &DenseDelta) -> SparseDelta {
    let mut out = SparseDelta::default();
    for (i, (p, n)) in dp.iter().zip(dn).enumerate() {
        if p.length() >= POSITION_EPSILON_M || n.length() >= NORMAL_EPSILON {
            out.indices.push(i as u32);
            out.positions.push(p.as_vec3());
            out.normals.push(n.as_vec3());
        }
    }
    out
}

/// Vertex colours of the skin: lips tinted red, a dark lash line along each upper lid.
fn skin_colors(model: &Model) -> Vec<Vec3> {
    let skin = &model.skin;
    let lip = DVec3::new(0.62, 0.33, 0.37);
    let lash = DVec3::new(0.12, 0.09, 0.09);
    (0..skin.closed.len())
        .map(|v| {
            let c = skin.closed[v];
            let dy =
                if skin.margin[v] == skin::Margin::LowerLip { -1e-9 } else { c.y - super::sculpt::MOUTH_Y };
            let border = if dy >= 0.0 { mouth::upper_lip_height(c.x) } else { mouth::lower_lip_depth(c.x) };
            let inside = mouth::smoothstep(MOUTH_HALF_WIDTH_M + 0.001, MOUTH_HALF_WIDTH_M - 0.002, c.x.abs());
            let lips =
                if c.z > 0.03 { mouth::smoothstep(-0.0008, 0.0008, border - dy.abs()) * inside } else { 0.0 };
            let mut colour = DVec3::ONE.lerp(lip, lips);
            let near_lid = skin.margin[v] == skin::Margin::UpperLid
                || (skin.eye_span(skin.azimuth_of[v]).is_some()
                    && skin.row_of[v] + 1 == skin.eye_row
                    && skin.rows[skin.row_of[v]].elevation_rad == 0.0);
            if near_lid {
                colour = if skin.margin[v] == skin::Margin::UpperLid { lash } else { colour.lerp(lash, 0.5) };
            }
            colour.as_vec3()
        })
        .collect()
}
