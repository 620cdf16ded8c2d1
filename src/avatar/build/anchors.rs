//! The 68 landmark anchors (iBUG 300-W order, `faces.md` §1), each on a vertex of the skin or
//! the brows, found from the geometry: lid and lip margins on the slits' edges, the jaw line on
//! the frontal outline, brows on their upper edge. Pairs are exact mirror images: the +X member
//! is found and its partner is the mirror vertex.

use glam::DVec3;

use super::brows;
use super::model::Model;
use super::mouth::{lower_lip_depth, upper_lip_height};
use super::sculpt::MOUTH_Y;

/// Index of the skin and brows primitives in the mesh.
pub const SKIN: u32 = 0;
/// See [`SKIN`].
pub const BROWS: u32 = 1;

/// A landmark anchored on a primitive's triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    /// Primitive index in the mesh.
    pub primitive: u32,
    /// Triangle of that primitive.
    pub triangle: u32,
    /// Barycentric weights of the triangle's vertices.
    pub barycentric: [f32; 3],
}

/// The iBUG mirror partner of landmark `i` (0-based).
#[must_use]
pub fn mirror_landmark(i: usize) -> usize {
    const PAIRS: [(usize, usize); 29] = [
        (17, 26),
        (18, 25),
        (19, 24),
        (20, 23),
        (21, 22),
        (31, 35),
        (32, 34),
        (36, 45),
        (37, 44),
        (38, 43),
        (39, 42),
        (40, 47),
        (41, 46),
        (48, 54),
        (49, 53),
        (50, 52),
        (55, 59),
        (56, 58),
        (60, 64),
        (61, 63),
        (65, 67),
        (0, 16),
        (1, 15),
        (2, 14),
        (3, 13),
        (4, 12),
        (5, 11),
        (6, 10),
        (7, 9), // jaw
    ];
    PAIRS
        .iter()
        .find_map(|&(a, b)| {
            if a == i {
                Some(b)
            } else if b == i {
                Some(a)
            } else {
                None
            }
        })
        .unwrap_or(i)
}

/// The 68 anchors of a model.
#[must_use]
pub fn anchors(model: &Model) -> Vec<Anchor> {
    let on = place(model);
    on.iter()
        .map(|&(primitive, vertex)| {
            let triangles =
                if primitive == SKIN { &model.skin.part.triangles } else { &model.brows.part.triangles };
            let (t, slot) = triangles
                .iter()
                .enumerate()
                .find_map(|(t, tri)| tri.iter().position(|&i| i == vertex).map(|slot| (t, slot)))
                .expect("every anchor vertex is used by a triangle");
            let mut barycentric = [0.0; 3];
            barycentric[slot] = 1.0;
            Anchor { primitive, triangle: t as u32, barycentric }
        })
        .collect()
}

/// (primitive, vertex) of each landmark.
fn place(model: &Model) -> Vec<(u32, u32)> {
    let skin = &model.skin;
    let n = skin.azimuths.len();
    let pos = |v: u32| skin.part.positions[v as usize];
    // The +X column whose vertex on `row` is nearest `x`.
    let column_near = |row: usize, x: f64| {
        (0..=n / 2).min_by(|&a, &b| {
            (pos(skin.grid(row, a)).x - x).abs().total_cmp(&(pos(skin.grid(row, b)).x - x).abs())
        })
    };
    let band_row_near = |y: f64| {
        (0..skin.rows.len())
            .filter(|&r| skin.rows[r].elevation_rad == 0.0)
            .min_by(|&a, &b| (skin.rows[a].origin_y - y).abs().total_cmp(&(skin.rows[b].origin_y - y).abs()))
            .unwrap_or(0)
    };
    let at = |row: usize, x: f64| skin.grid(row, column_near(row, x).unwrap_or(0));
    let mut right: [Option<(u32, u32)>; 68] = [None; 68];
    macro_rules! set {
        ($i:expr, $primitive:expr, $v:expr) => {
            right[$i] = Some(($primitive, $v))
        };
    }

    // Jaw 16..12 on the frontal outline at ear to jaw-angle heights: the widest face vertex of
    // each row; 11..8 where each column's surface turns from facing forward to facing down.
    for (k, y) in [(16, -0.004), (15, -0.026), (14, -0.046), (13, -0.064), (12, -0.082)] {
        let row = band_row_near(y);
        let widest = (0..=n / 2)
            .map(|j| skin.grid(row, j))
            .filter(|&v| pos(v).z > 0.0)
            .max_by(|&a, &b| pos(a).x.total_cmp(&pos(b).x));
        set!(k, SKIN, widest.unwrap_or(0));
    }
    // 11..9 on an elliptical arc from 12 down to the chin 8 (the lower outline seen frontally):
    // the frontmost skin vertex within 2.5 mm of each arc point in the frontal plane.
    let chin_row = (skin.mouth_row..skin.rows.len())
        .find(|&r| model.skin_normals[skin.grid(r, 0) as usize].z < 0.05)
        .unwrap_or(skin.mouth_row);
    set!(8, SKIN, skin.grid(chin_row, 0));
    let (angle_start, chin) = (pos(right[12].map_or(0, |r| r.1)), pos(skin.grid(chin_row, 0)));
    for (k, angle_deg) in [(11, 22.5f64), (10, 45.0), (9, 67.5)] {
        let (s, c) = angle_deg.to_radians().sin_cos();
        let target = DVec3::new(angle_start.x * c, angle_start.y + (chin.y - angle_start.y) * s, 0.0);
        let frontmost = (0..skin.closed.len() as u32)
            .filter(|&v| pos(v).x >= 0.0 && (pos(v) - target).truncate().length() < 0.0025)
            .max_by(|&a, &b| pos(a).z.total_cmp(&pos(b).z));
        set!(k, SKIN, frontmost.unwrap_or(0));
    }
    // Brows 22..26 (inner to outer, +X) on the brow strip's upper edge.
    for (k, quarter) in [(22, 0), (23, 1), (24, 2), (25, 3), (26, 4)] {
        set!(k, BROWS, brows::upper_edge(quarter * brows::STEPS_ALONG / 4));
    }
    // Nose: 27 nasion .. 30 tip on the midline; 33 subnasale the deepest midline point between
    // tip and mouth; 34, 35 across the nostril base.
    let midline = |r: usize| skin.grid(r, 0);
    let band: Vec<usize> = (0..skin.rows.len()).filter(|&r| skin.rows[r].elevation_rad == 0.0).collect();
    let tip_row = band
        .iter()
        .copied()
        .filter(|&r| skin.rows[r].origin_y < 0.0 && skin.rows[r].origin_y > MOUTH_Y)
        .max_by(|&a, &b| pos(midline(a)).z.total_cmp(&pos(midline(b)).z))
        .unwrap_or(0);
    let nasion_row = band_row_near(0.004);
    set!(27, SKIN, midline(nasion_row));
    set!(28, SKIN, midline(nasion_row + (tip_row - nasion_row) / 3));
    set!(29, SKIN, midline(nasion_row + 2 * (tip_row - nasion_row) / 3));
    set!(30, SKIN, midline(tip_row));
    let subnasale_row = (tip_row..skin.mouth_row)
        .min_by(|&a, &b| pos(midline(a)).z.total_cmp(&pos(midline(b)).z))
        .unwrap_or(tip_row);
    set!(33, SKIN, midline(subnasale_row));
    set!(34, SKIN, at(subnasale_row, 0.0065));
    set!(35, SKIN, at(subnasale_row.saturating_sub(1), 0.0125));
    // Eye 42..47 (+X): corners, then the upper margin at a third and two thirds, and the lower
    // margin's copies in the same columns (so a blink brings 43, 44 onto 47, 46).
    let (inner, outer) = skin.eye_corner_cols;
    let third = |k: usize| inner + ((outer - inner) * k + 1) / 3;
    set!(42, SKIN, skin.grid(skin.eye_row, inner));
    set!(45, SKIN, skin.grid(skin.eye_row, outer));
    set!(43, SKIN, skin.grid(skin.eye_row, third(1)));
    set!(44, SKIN, skin.grid(skin.eye_row, third(2)));
    set!(47, SKIN, skin.lower_copy(skin.eye_row, third(1)).unwrap_or(0));
    set!(46, SKIN, skin.lower_copy(skin.eye_row, third(2)).unwrap_or(0));
    // Lips: 54 the +X corner; outer 51..53 on the upper vermilion border, 55..57 on the lower;
    // inner 62..64 on the upper lip's edge, 65, 66 on the lower lip's edge copies.
    let corner = skin.mouth_corner_col;
    set!(54, SKIN, skin.grid(skin.mouth_row, corner));
    for (k, x) in [(51, 0.0), (52, 0.0075), (53, 0.019)] {
        set!(k, SKIN, at(band_row_near(MOUTH_Y + upper_lip_height(x)), x));
    }
    for (k, x) in [(57, 0.0), (56, 0.0085), (55, 0.019)] {
        set!(k, SKIN, at(band_row_near(MOUTH_Y - lower_lip_depth(x)), x));
    }
    let inner_col = |x: f64| column_near(skin.mouth_row, x).unwrap_or(0).min(corner - 1);
    set!(62, SKIN, skin.grid(skin.mouth_row, 0));
    set!(63, SKIN, skin.grid(skin.mouth_row, inner_col(0.012)));
    set!(64, SKIN, skin.grid(skin.mouth_row, corner - 1));
    set!(66, SKIN, skin.lower_copy(skin.mouth_row, 0).unwrap_or(0));
    set!(65, SKIN, skin.lower_copy(skin.mouth_row, inner_col(0.012)).unwrap_or(0));

    (0..68)
        .map(|i| match right[i] {
            Some(found) => found,
            None => {
                let (primitive, v) =
                    right[mirror_landmark(i)].expect("every landmark or its partner is placed");
                let mirror = if primitive == SKIN { &skin.part.mirror } else { &model.brows.part.mirror };
                (primitive, mirror[v as usize])
            }
        })
        .collect()
}
